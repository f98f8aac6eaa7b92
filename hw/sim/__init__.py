"""The Drake dual-Panda simulator behind `hw.backend.Backend`: `hw.sim.backend.SimBackend`."""
