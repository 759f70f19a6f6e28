"""Scoring the tool's outputs against ground truth a user can supply.

* :mod:`~mtvideo.evaluation.gt3d` reads 3D MOTChallenge ground truth (boxes + ground positions);
* :mod:`~mtvideo.evaluation.trajectories` scores a ``<stem>.tracks.csv`` against it (recall, BEV
  and distance errors, uncertainty coverage, prediction against the true future, HOTA/IDF1);
* :mod:`~mtvideo.evaluation.predictor` scores predictors on ETH/UCY ``frame ped x y`` files.
"""
