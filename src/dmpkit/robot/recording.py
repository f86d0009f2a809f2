"""What an execution loop records: one row per controller tick, and the physical contacts.

:class:`TickRecorder` keeps the rows of a run in arrays allocated before the run (sized from its
duration, grown by whole chunks should a run have more ticks), so a tick writes into memory it
already has and never copies what came before; :meth:`TickRecorder.log` hands them over as an
:class:`ExecutionLog`. :class:`ContactRecorder` turns the contacts found after every physics step
(:func:`~dmpkit.robot.physics.contact_touches`) into :class:`ContactEvent` objects, one per
physical contact, merging the chatter of MuJoCo's soft contacts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from dmpkit._validation import positive_float, positive_int
from dmpkit.data.trajectory import Trajectory
from dmpkit.robot.physics import Touch

__all__ = ["ContactEvent", "ContactRecorder", "ExecutionLog", "TickRecorder"]

#: Rows added at once when a run outgrows the arrays allocated for it.
CHUNK = 4096

#: Most rows allocated at the start of a run (about 41 minutes at 420 Hz); longer runs grow.
MAX_CAPACITY = 1 << 20


@dataclass
class ContactEvent:
    """One physical contact between two geoms, from its onset to its end.

    MuJoCo's soft contacts chatter: two geoms that hit touch, separate for a physics step or two
    and touch again. The loop merges touches of the same geom pair that are less than its
    ``contact_merge_gap`` apart into one event, so one hit is one event.

    Attributes
    ----------
    t : float
        Onset (s, simulation clock): the time of the first physics state with the contact.
    geom1, geom2 : str
        The geoms, in the order of their ids.
    position : array (3,)
        Contact point at the onset (world frame).
    normal_force : float
        Normal force at the onset (N).
    t_end : float or None
        Time of the first state without the contact after its last touch; ``None`` while the
        contact lasts.
    impulse : float
        Normal impulse ``sum_k F_k h`` over the physics steps of all touches (N s).
    peak_force : float
        Largest normal force (N), summed over the pair's contact points in one step.
    peak_position : array (3,)
        Contact point (force-weighted over the pair's points) at the peak force.
    normal : array (3,)
        Contact normal at the peak force, pointing from ``geom1`` to ``geom2``.
    touches : int
        Number of touches merged into this event.
    """

    t: float
    geom1: str
    geom2: str
    position: np.ndarray
    normal_force: float
    t_end: float | None = None
    impulse: float = 0.0
    peak_force: float = 0.0
    peak_position: np.ndarray | None = None
    normal: np.ndarray | None = None
    touches: int = 1

    @property
    def active(self) -> bool:
        """True while the contact lasts."""
        return self.t_end is None

    @property
    def duration(self) -> float:
        """``t_end - t`` (s); ``nan`` while the contact lasts."""
        return float("nan") if self.t_end is None else self.t_end - self.t

    def involves(self, geom: str) -> bool:
        """Return True when ``geom`` is one of the two geoms."""
        return geom in (self.geom1, self.geom2)

    def other(self, geom: str) -> str:
        """Return the geom touching ``geom`` (``ValueError`` when it is not in the contact)."""
        if geom == self.geom1:
            return self.geom2
        if geom == self.geom2:
            return self.geom1
        raise ValueError(f"geom: {geom!r} is not in the contact {self.geom1!r}-{self.geom2!r}")


class ContactRecorder:
    """Contact events built from the touches found after each physics step.

    A pair that starts touching opens an event, or reopens its last one when that ended at most
    ``merge_gap`` (plus half a physics step, for rounding) before; a pair that stops touching
    closes its event. While open, an event adds ``F h`` to its impulse at every step and keeps
    the force-weighted point and the unit normal of its largest force.

    Parameters
    ----------
    merge_gap : float
        Longest separation (s) of two touches of one pair that are one physical contact.
    timestep : float
        Physics step ``h`` (s).
    geom_name : callable
        ``geom_name(id) -> str``.
    max_events : int or None
        The most events kept (None: every one). Past that the oldest are forgotten, so a loop
        meant to run for hours holds bounded memory; the list holds between ``max_events`` and
        twice that many once it has overflowed (the oldest are dropped in one cut, not one by
        one).

    Attributes
    ----------
    events : list of ContactEvent
        The events kept, in the order of onset.
    n_events : int
        Events opened so far, the forgotten ones included.
    """

    def __init__(
        self,
        merge_gap: float,
        timestep: float,
        geom_name: Callable[[int], str],
        max_events: int | None = None,
    ) -> None:
        self.merge_gap = positive_float(merge_gap, "contact_merge_gap", allow_zero=True)
        self.timestep = positive_float(timestep, "timestep")
        self.geom_name = geom_name
        self.max_events = None if max_events is None else positive_int(max_events, "max_events")
        self.events: list[ContactEvent] = []
        self.n_events = 0
        self._open: dict[tuple[int, int], ContactEvent] = {}
        self._closed: dict[tuple[int, int], ContactEvent] = {}

    @property
    def active(self) -> list[ContactEvent]:
        """The contacts that last now."""
        return list(self._open.values())

    def update(self, now: float, touching: dict[tuple[int, int], Touch]) -> None:
        """Update the events from the touches of the state at time ``now``."""
        h = self.timestep
        for pair, touch in touching.items():
            event = self._open.get(pair)
            if event is None:
                event = self._reopen(pair, now)
                if event is None:
                    event = ContactEvent(
                        now, self.geom_name(pair[0]), self.geom_name(pair[1]), touch.position,
                        touch.force,
                    )
                    self._append(event)
                self._open[pair] = event
            f = touch.force
            event.impulse += f * h
            if f > event.peak_force or event.peak_position is None:
                event.peak_force = f
                event.peak_position = touch.weighted_position / f if f > 0 else touch.position
                norm = np.linalg.norm(touch.normal)
                event.normal = touch.normal / norm if norm > 0 else touch.normal
        for pair in [p for p in self._open if p not in touching]:
            event = self._open.pop(pair)
            event.t_end = now
            self._closed[pair] = event

    def _append(self, event: ContactEvent) -> None:
        self.events.append(event)
        self.n_events += 1
        if self.max_events is not None and len(self.events) >= 2 * self.max_events:
            del self.events[: len(self.events) - self.max_events]

    def since(self, n_events: int) -> list[ContactEvent]:
        """Return the kept events opened after the first ``n_events`` (see :attr:`n_events`)."""
        new = self.n_events - n_events
        return self.events[max(len(self.events) - new, 0) :] if new > 0 else []

    def _reopen(self, pair: tuple[int, int], now: float) -> ContactEvent | None:
        """Reopen the pair's last event if it ended within the merge gap; else return None."""
        last = self._closed.pop(pair, None)
        if last is None or now - last.t_end > self.merge_gap + 0.5 * self.timestep:
            return None
        last.t_end = None
        last.touches += 1
        return last


@dataclass
class ExecutionLog:
    """What one :meth:`ExecutionLoop.run` recorded, one row per controller tick.

    Attributes
    ----------
    t : array (T,)
        Tick times (s, simulation clock).
    q, qd : arrays (T, n)
        Measured joint positions and velocities (controller joint order, ``joint_names``).
    q_des, qd_des, qdd_des : arrays (T, n)
        Desired state sent to the controller.
    torque : array (T, n)
    qpos : array (T, nq)
        The full configuration (free bodies included), for rendering.
    sites : dict of str to array (T, 3)
        Recorded site positions.
    contacts : list of ContactEvent
        Contacts that began during the run, checked at every physics step, touches merged (one
        still lasting at the end of the run has ``t_end = None``).
    controller_time : array (T,)
        Wall time (s) of each tick's own work: runner steps, inverse dynamics and PD.
    wall_time, cpu_time, sim_time : float
        Wall-clock, process CPU and simulated duration of the run.
    site_velocities : dict of str to array (T, 3)
        Linear velocities (world frame, m/s) of the recorded sites.
    tick_time : array (T,)
        Wall time (s) of the whole tick: sensor events, callbacks and the controller's work.
    tick_cpu_time : array (T,)
        CPU time of this thread (s) for the same work: what the tick costs on a core of its
        own, without the time other processes take the core away (``time.thread_time``).
    dropped_ticks : int
        Ticks of the run not in the log (the oldest, beyond the loop's ``max_log_rows``).
    """

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    torque: np.ndarray
    qpos: np.ndarray
    sites: dict[str, np.ndarray]
    contacts: list[ContactEvent]
    controller_time: np.ndarray
    wall_time: float
    cpu_time: float
    sim_time: float
    site_velocities: dict[str, np.ndarray] = field(default_factory=dict)
    tick_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tick_cpu_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    dropped_ticks: int = 0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("inf")

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated seconds per second of this process's CPU time.

        The real-time factor on a core of its own, unaffected by other load on the machine.
        """
        return self.sim_time / self.cpu_time if self.cpu_time > 0 else float("inf")

    @property
    def tracking_error(self) -> np.ndarray:
        """``q_des - q`` at every tick, shape (T, n)."""
        return self.q_des - self.q

    def joint_trajectory(self) -> Trajectory:
        """Measured joint trajectory as a :class:`~dmpkit.Trajectory` (t, q, qd)."""
        return Trajectory(self.t, self.q, self.qd)

    def site_trajectory(self, name: str) -> Trajectory:
        """Cartesian trajectory of a recorded site."""
        if name not in self.sites:
            raise ValueError(f"name: site {name!r} was not recorded; recorded: {list(self.sites)}")
        return Trajectory(self.t, self.sites[name])


class TickRecorder:
    """The rows of one run, written into arrays allocated before it.

    Parameters
    ----------
    n_joints : int
        Number of controlled joints.
    nq : int
        Size of the full configuration ``qpos``.
    site_names : sequence of str
        Sites whose position and linear velocity every row holds.
    capacity : int
        Rows allocated at the start (the run's expected number of ticks, at most
        :data:`MAX_CAPACITY`). A run with more ticks gets another :data:`CHUNK` rows at a time,
        without copying the rows it has.
    max_rows : int, optional
        Keep only the last ``max_rows`` rows (a ring buffer, for a run meant to last hours): the
        memory held stays below ``max_rows`` plus one chunk of rows however long the run, and
        :meth:`log` hands over the last ``max_rows``. Default: every row.

    Attributes
    ----------
    n : int
        Rows written (all of them, also those no longer kept).
    dropped : int
        Rows no longer kept (the oldest), 0 without ``max_rows``.
    allocations : int
        How many times rows were allocated (1 when ``capacity`` sufficed).
    """

    def __init__(
        self,
        n_joints: int,
        nq: int,
        site_names: Sequence[str] = (),
        capacity: int = CHUNK,
        max_rows: int | None = None,
    ) -> None:
        if max_rows is not None:
            max_rows = positive_int(max_rows, "max_rows")
        self.max_rows = max_rows
        self._chunk_rows = CHUNK if max_rows is None else min(CHUNK, max_rows)
        self.dropped = 0
        self.site_names = list(site_names)
        widths: dict[str, int | None] = {
            "t": None, "controller_time": None, "tick_time": None, "tick_cpu_time": None,
            "q": n_joints, "qd": n_joints, "q_des": n_joints, "qd_des": n_joints,
            "qdd_des": n_joints, "torque": n_joints, "qpos": nq,
        }
        for name in self.site_names:
            widths["site:" + name] = 3
            widths["site_velocity:" + name] = 3
        self.widths = widths
        self._site_keys = [("site:" + n, "site_velocity:" + n) for n in self.site_names]
        self.n = 0
        self.allocations = 0
        self._chunks: list[dict[str, np.ndarray]] = []
        self._row = 0
        self._size = 0
        first = min(max(int(capacity), 1), MAX_CAPACITY)
        self._grow(first if max_rows is None else min(first, max_rows))

    def _grow(self, rows: int) -> None:
        if self.max_rows is not None:
            # The ring: the oldest chunk goes once the others hold the last max_rows rows.
            kept = sum(len(c["t"]) for c in self._chunks)
            while self._chunks and kept - len(self._chunks[0]["t"]) >= self.max_rows:
                rows = len(self._chunks.pop(0)["t"])
                kept -= rows
                self.dropped += rows
        self._chunk = {
            key: np.empty(rows if w is None else (rows, w)) for key, w in self.widths.items()
        }
        self._chunks.append(self._chunk)
        self.allocations += 1
        self._row = 0
        self._size = rows

    def add(
        self,
        t: float,
        q: np.ndarray,
        qd: np.ndarray,
        desired: tuple[np.ndarray, np.ndarray, np.ndarray],
        torque: np.ndarray,
        qpos: np.ndarray,
        sites: Sequence[tuple[np.ndarray, np.ndarray]] = (),
        times: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Write one tick's row.

        Parameters
        ----------
        t : float
            Tick time (s).
        q, qd : arrays (n,)
            Measured joint positions and velocities.
        desired : tuple of arrays (n,)
            Desired positions, velocities and accelerations.
        torque : array (n,)
        qpos : array (nq,)
        sites : sequence of (position, velocity)
            One pair of arrays (3,) per recorded site, in the order of ``site_names``.
        times : (float, float, float)
            Controller wall time, tick wall time and tick CPU time (s).
        """
        if self._row == self._size:
            self._grow(self._chunk_rows)
        i = self._row
        c = self._chunk
        c["t"][i] = t
        c["q"][i] = q
        c["qd"][i] = qd
        c["q_des"][i], c["qd_des"][i], c["qdd_des"][i] = desired
        c["torque"][i] = torque
        c["qpos"][i] = qpos
        for (position, velocity), (pkey, vkey) in zip(sites, self._site_keys, strict=True):
            c[pkey][i] = position
            c[vkey][i] = velocity
        c["controller_time"][i], c["tick_time"][i], c["tick_cpu_time"][i] = times
        self._row = i + 1
        self.n += 1

    def column(self, key: str) -> np.ndarray:
        """All rows kept of one column, shape (T,) or (T, width) (the last ``max_rows``)."""
        parts = [c[key] for c in self._chunks[:-1]] + [self._chunks[-1][key][: self._row]]
        out = parts[0].copy() if len(parts) == 1 else np.concatenate(parts)
        if self.max_rows is not None and len(out) > self.max_rows:
            out = out[len(out) - self.max_rows :].copy()
        return out

    @property
    def n_dropped(self) -> int:
        """Rows written but not in :meth:`log` (the oldest, beyond ``max_rows``)."""
        kept = sum(len(c["t"]) for c in self._chunks[:-1]) + self._row
        extra = 0 if self.max_rows is None else max(kept - self.max_rows, 0)
        return self.dropped + extra

    def log(
        self,
        joint_names: tuple[str, ...],
        contacts: list[ContactEvent],
        wall: float,
        cpu: float,
        sim: float,
    ) -> ExecutionLog:
        """Hand over the rows as an :class:`ExecutionLog`, with the run's contacts and times."""
        col = self.column
        return ExecutionLog(
            joint_names=joint_names,
            t=col("t"),
            q=col("q"),
            qd=col("qd"),
            q_des=col("q_des"),
            qd_des=col("qd_des"),
            qdd_des=col("qdd_des"),
            torque=col("torque"),
            qpos=col("qpos"),
            sites={name: col("site:" + name) for name in self.site_names},
            contacts=contacts,
            controller_time=col("controller_time"),
            wall_time=wall,
            cpu_time=cpu,
            sim_time=sim,
            site_velocities={name: col("site_velocity:" + name) for name in self.site_names},
            tick_time=col("tick_time"),
            tick_cpu_time=col("tick_cpu_time"),
            dropped_ticks=self.n_dropped,
        )
