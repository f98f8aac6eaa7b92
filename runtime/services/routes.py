"""What each service does, split between the service process and its worker: the service checks a
request against the message bounds before any work starts (a refusal comes at once, even while the
worker is busy), the worker computes the reply, the service keeps and logs it. The `*_work` builders run
in the worker (runtime/services/worker.py): they load the policy or perception there."""
from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import TypeVar

import rerun as rr

from models.config import AffordanceServiceConfig
from models.messages import MAX_PLAN_REQUEST_BYTES, PlanRequest, decode_plan, decode_plan_request
from models.service import AffordanceService, log_plan
from perception.config import PerceptionServiceConfig
from perception.messages import MAX_FRAME_BYTES, decode_frame
from perception.service import PerceptionService
from runtime.services.worker import Worker
from transport.keys import Keys
from transport.rpc import Handler

Request = TypeVar("Request")


class WorkError(RuntimeError):
    """The worker cannot make its work (a policy that does not resolve...)."""


def _guarded(check: Callable[[bytes], Request], worker: Worker,
             record: Callable[[Request, bytes], None]) -> Handler:
    def handle(payload: bytes) -> bytes:
        arrived = time.monotonic()
        request = check(payload)
        reply = worker.call(payload, arrived)
        record(request, reply)
        return reply
    return handle


def max_bytes(kind: str, keys: Keys) -> dict[str, int]:
    """The payload bound of each of `kind`'s keys, checked before a payload is read."""
    if kind == "perception":
        return {keys.observe: MAX_FRAME_BYTES, keys.latest_observation: 0}
    return {keys.plan: MAX_PLAN_REQUEST_BYTES}


# ---- perception ------------------------------------------------------------------------------------

def perception_work(config: PerceptionServiceConfig) -> Handler:
    return PerceptionService(config, recording=None).work


def perception_routes(config: PerceptionServiceConfig, recording: rr.RecordingStream | None, keys: Keys,
                      worker: Worker) -> dict[str, Handler]:
    service = PerceptionService(config, recording)
    return {keys.observe: _guarded(decode_frame, worker, service.keep), keys.latest_observation: service.latest}


# ---- affordance ------------------------------------------------------------------------------------

def affordance_work(settings: AffordanceServiceConfig, arms: tuple[str, ...]) -> Handler:
    from runtime.registry import ResolveError, make_policy  # here, in the worker: it pulls in the skills

    try:
        policy = make_policy(settings.policy, settings.params)
    except ResolveError as error:
        raise WorkError(f"services.affordance: {error}") from None
    return AffordanceService(policy, arms=arms).work


def affordance_routes(recording: rr.RecordingStream | None, keys: Keys, arms: tuple[str, ...],
                      worker: Worker) -> dict[str, Handler]:
    def record(request: PlanRequest, reply: bytes) -> None:
        if recording is not None:
            log_plan(recording, request.observation, decode_plan(reply))

    return {keys.plan: _guarded(functools.partial(decode_plan_request, known_arms=arms), worker, record)}
