"""The studies: users of the library that answer one question each, from the bundled scenarios
(package data, `mjchain.assets.bundled_scenarios`) or from files given explicitly, in any
folder (nothing is found relative to a checkout or the working folder).

* `mjchain.studies.leaderboard`: the leaderboard (tasks once, the roster), its expansion per
  robot and its leaderboard (``mjchain leaderboard``);
* `mjchain.studies.peaking`: the peaking ablation and k1 sweep (``mjchain peaking``);
* `mjchain.studies.claims`: the paper's claims checked from a paper suite's logs
  (``mjchain claims``);
* `mjchain.studies.sweeps`: the sweeps' science, the onset over seeds, the onset law and the
  random starts (``mjchain sweep-study``);
* `mjchain.studies.robots`: the kinematic–dynamic gap, peaking and saturation per robot
  (``mjchain robots-study``).
"""
