"""Real Pandas: one bridge process per arm owns the arm's FCI connection (through a driver: franky for
FR3, panda-py for Panda), guards its set-point stream with a watchdog and speaks Zenoh; `FrankaBackend`
is the runtime's side of those bridges. No module the runtime process imports loads libfranka: the
drivers are imported by the bridge only, when it starts."""
