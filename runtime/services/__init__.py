"""The services as the runtime runs them: the `services:` section, launching them for a run, the
`runtime serve` command and the process it runs. The Zenoh plumbing itself is `transport/`."""
