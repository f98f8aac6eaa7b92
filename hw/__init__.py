"""Robot backends behind one hardware-shaped interface (`hw.backend.Backend`).

`hw.sim` is the Drake dual-Panda plant; a real-robot backend lives in its own folder beside it.
"""
