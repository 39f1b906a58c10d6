"""The time split that ``scancloud bench train`` prints beside its figure."""

from bench.train import loop_split
from scancloud.ddpg import History


def test_loop_split_reads_the_learning_time_and_the_child_per_step() -> None:
    h = History(steps=1_000, wall_s=14.0, eval_s=1.0, demo_s=3.0, update_s=7.5, wait_s=1.25)
    h.collect_env_s, h.collect_act_s = 2.5, 0.75
    assert loop_split(h) == (
        "parallel loop: the learner updated 75% of the time and waited for the child 12%; "
        "the child stepped the environment 2.50 ms a step and acted 0.75 ms a step"
    )
