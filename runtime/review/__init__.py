"""`runtime review`: why a run failed, read from its recording and verdict (analysis, evidence), as text
(layout) or JSON; key frames as PNGs (frames), a blueprint made for the failure and the viewer opened on
it (blueprint, viewer), and where two runs diverge (compare). The command: runtime/review/cli.py."""
