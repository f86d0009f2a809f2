"""The real-time claim of every experiment's report, judged by one rule.

Every experiment that runs the robot at 420 Hz states Schaal's (2006) [1]_ claim that its
computations run in real time, and judges it by the rule of :mod:`dmpkit.robot.realtime`: a tick's
work is what the controller computes in it (not the physics), a deadline miss is a tick whose
work exceeds the budget in thread CPU time, and the claim holds when at most 0.1 % of the ticks
miss and none takes more than twice the budget. :func:`tick_summary` summarises a run's ticks with
the machine's load at the time, :func:`real_time_claim` turns one into the report's
:class:`~dmpkit.experiments.base.Claim` (a run under a background load,
:func:`~dmpkit.robot.realtime.busy_core`, is one more claim beside it).

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
   https://doi.org/10.1007/4-431-31381-8_23
"""

from __future__ import annotations

from typing import Any

from dmpkit.experiments.base import Claim
from dmpkit.robot.realtime import RULE, describe_ticks, machine_load, summarise_ticks

__all__ = ["PAPER", "real_time_claim", "tick_summary"]

#: What the paper reports of its robots' computations.
PAPER = "all computations in real time at 420 Hz (Schaal 2006)"


def tick_summary(cpu: Any, wall: Any, budget: float) -> dict[str, Any]:
    """Summarise a run's ticks (:func:`~dmpkit.robot.realtime.summarise_ticks`) with the load now.

    Parameters
    ----------
    cpu, wall : array_like (N,)
        Thread CPU and wall-clock seconds of each tick's work (the loop's ``timing``, or a log's
        ``tick_cpu_time`` and ``tick_time``).
    budget : float
        The controller period (s).
    """
    return summarise_ticks(cpu, wall, budget, load=machine_load())


def real_time_claim(
    statement: str,
    summary: dict[str, Any],
    *,
    work: str,
    note: str = "",
) -> Claim:
    """Return the report's real-time claim: the run's tick times judged by the one rule.

    Parameters
    ----------
    statement : str
        What is claimed (e.g. "All computations run in real time at 420 Hz").
    summary : dict
        The run's :func:`tick_summary`; the claim holds where it is real time by the rule.
    work : str
        What a tick's work is in this experiment (e.g. "events, 30-DOF DMP step, inverse
        dynamics, PD").
    note : str
        What else a reader needs (appended to the rule).
    """
    measured = f"work per tick ({work}): {describe_ticks(summary)}"
    return Claim(statement, PAPER, measured, bool(summary["real_time"]),
                 RULE + (" " + note if note else ""))
