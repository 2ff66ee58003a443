"""kite_mj: evolve neural controllers for a four-line particle kite in MuJoCo.

Start with kite_mj.kite.Kite.build() (the model), kite_mj.rollout.fly (trials
of one or many kites) and kite_mj.evolve.Evolution (the microbial GA or
CMA-ES); kite_mj.gym and kite_mj.env are the Gymnasium and dm_control
environments, kite_mj.grid the experiment grids. The command line is
kite_mj.cli (`kite-mj`).
"""

__version__ = "0.1.0"
