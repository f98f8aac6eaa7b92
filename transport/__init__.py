"""Zenoh plumbing shared by every process of a run: the message codec and typed field readers, request
and reply, liveliness, key expressions, session configs. Below every domain layer: it imports none."""
