"""Our versions of the paper's evaluation (Sec. V): ``scancloud reproduce``.

* :mod:`~scancloud.reproduction.grid_size`: Fig. 6, held-out shape accuracy against the
  signature's grid side ``m``, per medium (one classifier trained per ``m``);
* :mod:`~scancloud.reproduction.convergence`: Table III, DDPG training steps until the
  evaluation return settles, per grid side and medium;
* :mod:`~scancloud.reproduction.reward_choices`: Table II, held-out classification accuracy of
  a cart trained on each reward choice (amplitude, RoI, classification, combined);
* :mod:`~scancloud.reproduction.detection`: Fig. 5, detection rate against the Peplinski
  soil's bulk density and volumetric water;
* :mod:`~scancloud.reproduction.report`: the Markdown tables beside the paper's numbers
  (:mod:`~scancloud.reproduction.paper`) and the PNG plots;
* :mod:`~scancloud.reproduction.protocol`: the full and the quick protocol's sizes.
"""
