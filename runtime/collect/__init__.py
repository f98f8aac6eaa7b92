"""`runtime collect`: the training data of BiAffordance, from the runtime's own episodes.

Seeded episodes of the configured task (the heuristics of `robot.yaml`, or any skills a config names)
over the training split, balanced over the 10 training categories (specs.py); each finished episode
becomes one record of models/data/episodes.py (record.py) and is committed to the collection folder at
once (folder.py), so a rerun of the same command continues where it stopped and folders of one
collection merge (`runtime collect-merge`). Episodes run in local processes or as Ray tasks
(runtime/episode_pool.py).

Where this differs from the paper's collection, and why:
- Full 7-DoF arms with friction grasps, no floating grippers, no part locked to its gripper: the
  labels must be those of the robot that will execute the policy; a grasp that pivots or slips on the
  carry is a failure here, where the reference would have welded the part to the hand.
- Both arms grasp at once (pick), with the runtime's retries (untried candidates, the x axis turned);
  a record holds the grasps the arms last closed at, the plan's observation and its M.
- One record per full episode (no staged grasp-only trials yet), so a negative is charged to the
  phase that failed the whole episode.
- Labels at real size: the paper's collection thresholds scaled like `success_paper`
  (record.py). Recording is off (no .rrd, no scene logging); the camera renders only the frames the
  skills ask for. Neither changes an episode: the lockstep clock makes it a function of its seed."""
