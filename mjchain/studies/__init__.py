"""The studies: users of the library that answer one question each, from the bundled scenarios
(package data, `mjchain.assets.bundled_scenarios`) or from files given explicitly, in any
folder (nothing is found relative to a checkout or the working folder).

* `mjchain.studies.tasks`: the leaderboard's file (tasks once, their families and criteria,
  the roster) and its scaling per robot; `mjchain.studies.families`: the draws of a task's
  instances from a seed; `mjchain.studies.board`: the board over those instances, its files
  and its check, `mjchain.studies.rankings` its statistics table (``mjchain leaderboard``);
  `mjchain.studies.leaderboard`: the single-run tables of a folder of scenario files with
  ``leaderboard:`` blocks (``mjchain leaderboard --scenarios DIR``);
* `mjchain.studies.peaking`: the peaking ablation and k1 sweep (``mjchain peaking``);
* `mjchain.studies.claims`: the paper's claims checked from a paper suite's logs
  (``mjchain claims``);
* `mjchain.studies.sweeps`: the sweeps' science, the onset over seeds, the onset law and the
  random starts (``mjchain sweep-study``);
* `mjchain.studies.robots`: the kinematic–dynamic gap, peaking and saturation per robot
  (``mjchain robots-study``).
"""
