"""The RSI virtual controller: KR C4 RSI semantics on the twin's robot.

Two layers:

* :class:`RSIController` — the controller's cycle logic, with no clock and no socket:
  :meth:`~RSIController.telegram` builds this cycle's ``<Rob>``; :meth:`~RSIController.finish_cycle`
  takes the replies that arrived in time (and those that arrived after the deadline), applies the
  accounting rule and the corrections, and moves the robot one cycle.  Tests drive it directly,
  so the accounting is exact and independent of timing.
* :class:`UDPRunner` — the wall clock and the socket: one telegram per cycle (4 ms; 12 ms in IPO
  mode) to the sensor, replies timestamped by the kernel (``SO_TIMESTAMPNS``), so a reply counts
  as in time by when it *arrived*, not by when this process got round to reading it; host stalls
  (the twin waking late) are measured and reported apart from late replies.

The accounting rule (the ETHERNET object of a KR C4): every cycle whose reply with the cycle's
IPOC did not arrive before the next cycle is *late* — missing, arrived late, wrong IPOC or
unparseable alike.  ``Delay`` (sent in ``<Delay D=..>``) counts late cycles in a row and falls
back to 0 with the next reply in time; when it reaches ``Timeout`` RSI stops.  Over a late cycle a
RECEIVE element keeps its last value if ``HOLDON="1"`` (so in relative mode the last increment is
applied again, as on the robot) and is 0 otherwise.  After a stop nothing more is sent.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field

import numpy as np

from twin.comms.backend import inv_frame, kuka_to_matrix, matrix_to_kuka, matrix_to_pose, pose_to_matrix, rotation_angle_deg
from twin.comms.rsi_config import AXIS_KEYS, CARTESIAN_KEYS, RSIConfig
from twin.comms.rsi_protocol import RobBuilder, RSIProtocolError, parse_telegram
from twin.comms.rsi_log import CycleLog
from twin.comms.udp import TimestampedSocket

__all__ = ["RSIController", "UDPRunner", "CycleResult", "OUTCOMES"]

#: Per-cycle outcomes in the log.
OUTCOMES = ("ok", "late", "wrong_ipoc", "malformed", "missing")


@dataclass
class CycleResult:
    """What one cycle did.

    Attributes:
        ipoc: the cycle's IPOC.
        outcome: one of :data:`OUTCOMES`.
        delay: the Delay counter after this cycle.
        stopped: RSI stopped in this cycle.
        reason: the stop reason (empty unless stopped).
    """

    ipoc: int
    outcome: str
    delay: int
    stopped: bool = False
    reason: str = ""


@dataclass
class _Counters:
    cycles: int = 0
    ok: int = 0
    late: int = 0
    wrong_ipoc: int = 0
    malformed: int = 0
    missing: int = 0
    duplicates: int = 0
    stale: int = 0
    max_delay: int = 0
    extra: dict = field(default_factory=dict)


class RSIController:
    """The robot side of RSI on a :class:`twin.comms.backend.RobotBackend`.

    Args:
        cfg: the RSI Ethernet configuration (Timeout, limits, SEND/RECEIVE lists).
        backend: the robot.
        cycle_s: cycle time, 0.004 (IPO_FAST) or 0.012 (IPO).
        tool: ``$TOOL`` as a 4×4 matrix (flange → TCP, m); identity if None.
        base: ``$BASE`` as a 4×4 matrix (robot base → base frame, m); identity if None.
        ipoc0: IPOC of the first cycle; IPOC advances by the cycle in ms.
        log: a :class:`twin.comms.rsi_log.CycleLog` to append to (one is made if None).
        io: digital outputs ``{index: bool}`` shared with the KRL interpreter (``Digout.oN``).
    """

    def __init__(self, cfg: RSIConfig, backend, cycle_s: float = 0.004, tool=None, base=None,
                 ipoc0: int = 0, log: CycleLog | None = None, io: dict | None = None):
        self.cfg = cfg
        self.backend = backend
        self.cycle_s = float(cycle_s)
        self.cycle_ms = int(round(self.cycle_s * 1000))
        self.tool = np.eye(4) if tool is None else np.asarray(tool, float)
        self.base = np.eye(4) if base is None else np.asarray(base, float)
        self.builder = RobBuilder(cfg)
        self._base_inv = inv_frame(self.base)
        self._tool_inv = inv_frame(self.tool)
        self.ipoc = int(ipoc0)
        self.delay = 0
        self.n = _Counters()
        self.stopped = False
        self.stop_reason = ""
        self.io = io if io is not None else {}
        self.log = log if log is not None else CycleLog()
        self.held: dict[str, float] = {e.tag: 0.0 for e in cfg.receive if e.type != "STRING"}
        self.received: dict[str, float] = dict(self.held)
        self.corr_pos = np.zeros(6)   # overall RKorr: X, Y, Z mm, A, B, C deg
        self.corr_ax = np.zeros(6)    # overall AK: A1..A6 deg
        self.stop_requested = False   # a Stop element was received (ends RSI_MOVECORR)
        self.lag_cycles = 0.0         # how many cycles of max axis speed the setpoint trails its target
        self.lag_axis = 0
        self.q_set = np.array(backend.joint_positions(), dtype=float)
        self.q_nom = self.q_set.copy()
        self.T_nom = None             # nominal TCP in BASE (4×4) when the path is Cartesian
        self._cache = None
        self._has_rkorr = bool(cfg.receives("RKorr"))
        self._has_ak = bool(cfg.receives("AK"))
        self._sent_ipoc = None
        self._rsol = None
        self._nom_T = None
        self._digouts = [(e.tag, int(e.attr[1:])) for e in self.builder.extras
                         if e.group == "Digout" and e.attr and e.attr[1:].isdigit()]
        self._torques = [(e.tag, AXIS_KEYS.index(e.attr)) for e in self.builder.extras
                         if e.group == "GearTorque" and e.attr in AXIS_KEYS]
        self._corrsum = [(e.tag, CARTESIAN_KEYS.index(e.attr)) for e in self.builder.extras
                         if e.group == "CorrSum" and e.attr in CARTESIAN_KEYS]

    # ---- the path the program asks for -------------------------------------------------------
    def set_nominal_joints(self, q) -> None:
        """The program's joint setpoint for this cycle ``(6,) rad`` (PTP, holding still)."""
        self.q_nom = np.asarray(q, dtype=float)
        self.T_nom = None

    def set_frames(self, tool=None, base=None) -> None:
        """Change ``$TOOL``/``$BASE`` (4×4, m) while RSI runs; the path continues from the current setpoint."""
        if tool is not None:
            self.tool = np.asarray(tool, float)
            self._tool_inv = inv_frame(self.tool)
        if base is not None:
            self.base = np.asarray(base, float)
            self._base_inv = inv_frame(self.base)
        self._cache = self._rsol = self._nom_T = None

    def set_nominal_pose(self, T_base_tcp) -> None:
        """The program's TCP setpoint for this cycle in BASE, 4×4 (m) (LIN, CIRC)."""
        self.T_nom = np.asarray(T_base_tcp, dtype=float)

    # ---- state -------------------------------------------------------------------------------
    def tcp_matrix(self, q) -> np.ndarray:
        """TCP in BASE for joints ``q`` (4×4, m), via the backend's forward kinematics."""
        pos, quat = self.backend.fk(np.asarray(q, dtype=float))
        return self._base_inv @ pose_to_matrix(pos, quat) @ self.tool

    def telegram(self) -> bytes | None:
        """This cycle's ``<Rob TYPE="KUKA">``, or None once RSI has stopped."""
        if self.stopped:
            return None
        q = self.backend.joint_positions()
        rist = matrix_to_kuka(self.tcp_matrix(q))
        if self._rsol is None or self._rsol[0] != self.q_set.tobytes():
            self._rsol = (self.q_set.tobytes(), matrix_to_kuka(self.tcp_matrix(self.q_set)))
        rsol = self._rsol[1]
        extras = {}
        for tag, idx in self._digouts:
            extras[tag] = int(bool(self.io.get(idx, False)))
        if self._torques:
            f = getattr(self.backend, "joint_torques", None)
            tau = f() if callable(f) else np.zeros(6)
            for tag, i in self._torques:
                extras[tag] = float(tau[i])
        for tag, i in self._corrsum:      # POSCORR's overall correction, wired to the ETHERNET object
            extras[tag] = float(self.corr_pos[i])
        self._sent_ipoc = self.ipoc
        return self.builder.build(self.ipoc, rist, rsol, np.degrees(q), np.degrees(self.q_set), self.delay, extras)

    # ---- one cycle -----------------------------------------------------------------------------
    def finish_cycle(self, replies=(), late_replies=(), latency_us: float = math.nan,
                     stall_ms: float = 0.0, t_s: float = math.nan) -> CycleResult:
        """End the cycle: account the replies, apply corrections, move the robot one cycle.

        Args:
            replies: datagrams (bytes) that arrived before the deadline.
            late_replies: datagrams that arrived after the deadline (counted, never applied).
            latency_us: reply latency of the matching reply (for the log).
            stall_ms: how late the host woke for this cycle (for the log).
            t_s: wall time of the cycle (for the log).
        """
        if self.stopped:
            raise RuntimeError("RSI has stopped; no further cycles")
        n = self.n
        n.cycles += 1
        ipoc = self.ipoc
        match = None
        saw_wrong = saw_bad = False
        for data in replies:
            try:
                tg = parse_telegram(data)
            except RSIProtocolError:
                saw_bad = True
                continue
            if tg.ipoc == ipoc and tg.root == "Sen":
                if match is None:
                    match = tg
                else:
                    n.duplicates += 1
            elif tg.ipoc < ipoc:
                n.stale += 1     # an answer to an earlier cycle, arriving after its deadline
                saw_wrong = True
            else:
                saw_wrong = True
        late_match = False
        for data in late_replies:
            try:
                tg = parse_telegram(data)
            except RSIProtocolError:
                continue
            late_match |= tg.ipoc == ipoc
        if match is not None:
            outcome = "ok"
            try:
                self._take(match)
            except RSIProtocolError:  # parsed, but its corrections are not usable: counted as malformed
                outcome = "malformed"
        else:
            outcome = "late" if late_match else "wrong_ipoc" if saw_wrong else "malformed" if saw_bad else "missing"
        if self.cfg.onlysend:
            outcome = "ok"
        if outcome == "ok":
            n.ok += 1
            self.delay = 0
        else:
            setattr(n, outcome, getattr(n, outcome) + 1)
            self.delay += 1
            n.max_delay = max(n.max_delay, self.delay)
            for e in self.cfg.receive:
                if e.type != "STRING":
                    self.received[e.tag] = self.held[e.tag] if e.holdon else 0.0
        if outcome != "ok" and self.delay >= self.cfg.timeout:
            self._stop(f"Timeout: {self.delay} late cycles in a row reached Timeout={self.cfg.timeout} "
                       f"(last IPOC {ipoc}, last outcome {outcome})")
        if not self.stopped:
            self._apply()
        if not self.stopped:
            self.backend.command(self.q_set)
            self.backend.step(self.cycle_s)
        res = CycleResult(ipoc=ipoc, outcome=outcome, delay=self.delay, stopped=self.stopped, reason=self.stop_reason)
        self.log.append(self, res, latency_us=latency_us, stall_ms=stall_ms, t_s=t_s)
        self.ipoc += self.cycle_ms
        return res

    def _take(self, tg) -> None:
        for e in self.cfg.receive:
            if e.type == "STRING":
                continue
            v = tg.get(e.tag, math.nan) if (e.tag in tg.fields) else (self.held[e.tag] if e.holdon else 0.0)
            if not math.isfinite(v):
                raise RSIProtocolError(f"IPOC {tg.ipoc}: {e.tag} is not a finite number")
            self.received[e.tag] = v
            self.held[e.tag] = v

    def _stop(self, reason: str) -> None:
        self.stopped = True
        self.stop_reason = reason

    def _apply(self) -> None:
        cfg = self.cfg
        rel = cfg.corr_mode == "relative"
        if self._has_rkorr:
            v = np.array([self.received.get(f"RKorr.{k}", 0.0) for k in CARTESIAN_KEYS])
            self.corr_pos = self.corr_pos + v if rel else v
        if self._has_ak:
            v = np.array([self.received.get(f"AK.{k}", 0.0) for k in AXIS_KEYS])
            self.corr_ax = self.corr_ax + v if rel else v
        if self.received.get("Stop", 0.0):
            self.stop_requested = True
        if "DiO" in self.received:
            self.n.extra["DiO"] = int(self.received["DiO"])
        # ---- limits (overall correction since RSI_ON) ----
        c = self.corr_pos
        for i, k in enumerate("XYZ"):
            if not cfg.pos_lower_mm[i] <= c[i] <= cfg.pos_upper_mm[i]:
                return self._stop(f"correction limit: overall RKorr.{k} = {c[i]:.3f} mm outside POSCORR "
                                  f"[{cfg.pos_lower_mm[i]:g}, {cfg.pos_upper_mm[i]:g}] mm (IPOC {self.ipoc})")
        if np.any(c[3:]):
            ang = rotation_angle_deg(kuka_to_matrix(np.r_[0, 0, 0, c[3:]]))
            if ang > cfg.max_rot_deg:
                return self._stop(f"correction limit: overall RKorr rotation {ang:.3f} deg > POSCORR MaxRotAngle "
                                  f"{cfg.max_rot_deg:g} deg (IPOC {self.ipoc})")
        a = self.corr_ax
        for i, k in enumerate(AXIS_KEYS):
            if not cfg.axis_lower_deg[i] <= a[i] <= cfg.axis_upper_deg[i]:
                return self._stop(f"correction limit: overall AK.{k} = {a[i]:.3f} deg outside AXISCORR "
                                  f"[{cfg.axis_lower_deg[i]:g}, {cfg.axis_upper_deg[i]:g}] deg (IPOC {self.ipoc})")
            if abs(a[i]) > cfg.axis_mon_deg[i]:
                return self._stop(f"correction limit: overall AK.{k} = {a[i]:.3f} deg beyond AXISCORRMON "
                                  f"Max{k} {cfg.axis_mon_deg[i]:g} deg (IPOC {self.ipoc})")
        # ---- target joints: nominal path + Cartesian correction + axis correction ----
        q_target = self._cartesian_target()
        if q_target is None:
            return
        if self._has_ak:
            q_target = q_target + np.radians(self.corr_ax)
        lo, hi = self.backend.joint_lower, self.backend.joint_upper
        bad = np.flatnonzero((q_target < lo - 1e-9) | (q_target > hi + 1e-9))
        if bad.size:
            i = int(bad[0])
            return self._stop(f"joint limit: A{i + 1} target {np.degrees(q_target[i]):.3f} deg outside "
                              f"[{np.degrees(lo[i]):.1f}, {np.degrees(hi[i]):.1f}] deg (IPOC {self.ipoc})")
        vmax = self.backend.max_speed * self.cycle_s
        self.q_set = self.q_set + np.clip(q_target - self.q_set, -vmax, vmax)
        lag = np.abs(q_target - self.q_set) / vmax
        self.lag_axis = int(np.argmax(lag))
        self.lag_cycles = float(lag[self.lag_axis])   # cycles the setpoint trails its target

    def _cartesian_target(self):
        c = self.corr_pos
        if self.T_nom is None and not np.any(c):
            return self.q_nom
        if self.T_nom is not None:
            T = self.T_nom
        else:
            if self._nom_T is None or self._nom_T[0] != self.q_nom.tobytes():
                self._nom_T = (self.q_nom.tobytes(), self.tcp_matrix(self.q_nom))
            T = self._nom_T[1]
        if np.any(c):
            Tc = kuka_to_matrix(c)
            T = T.copy()
            if self.cfg.ref_corr_sys == "TOOL":
                T = T @ Tc
            else:  # BASE / WORLD: translate along the base axes, rotate about them at the TCP
                T[:3, :3] = Tc[:3, :3] @ T[:3, :3]
                T[:3, 3] = T[:3, 3] + Tc[:3, 3]
        key = T.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        flange = self.base @ T @ self._tool_inv
        pos, quat = matrix_to_pose(flange)
        try:
            q = self.backend.ik(pos, quat, self.q_set)
        except Exception as exc:  # noqa: BLE001 - any IK failure is an unreachable correction
            q = None
            err = str(exc)
        else:
            err = "no solution"
        if q is None:
            self._stop(f"unreachable: corrected TCP {np.round(matrix_to_kuka(T), 2).tolist()} ({err}; IPOC {self.ipoc})")
            return None
        q = np.asarray(q, dtype=float)
        self._cache = (key, q)
        return q

    # ---- summary -----------------------------------------------------------------------------
    def summary(self) -> dict:
        """Counts and the stop reason, JSON-able."""
        n = self.n
        return {"cycles": n.cycles, "ok": n.ok, "late_total": n.cycles - n.ok, "late": n.late,
                "missing": n.missing, "wrong_ipoc": n.wrong_ipoc, "malformed": n.malformed,
                "duplicates": n.duplicates, "stale_replies": n.stale, "max_delay": n.max_delay,
                "timeout": self.cfg.timeout, "cycle_ms": self.cycle_s * 1000, "stopped": self.stopped,
                "stop_reason": self.stop_reason,
                "correction_mm_deg": [round(float(x), 4) for x in self.corr_pos]}


_IPOC_RE = re.compile(rb"<IPOC>\s*(\d+)\s*</IPOC>")


class UDPRunner:
    """Runs an :class:`RSIController` on the wall clock over UDP.

    Each cycle: send ``<Rob>`` at the tick; take replies as they arrive; as soon as the reply with
    this IPOC is in (or one cycle after the send without it) finish the cycle (corrections,
    physics); wait for the next tick.  A reply is in time when the kernel received it within one
    cycle of the telegram's send.

    A *host stall* is this process waking more than ``stall_ms`` after a tick (the VM or another
    process held the CPU): it is recorded with its length, the tick schedule restarts from now
    (the virtual controller's clock pauses, IPOC continues), and it is not a late reply.

    Args:
        ctrl: the controller.
        sensor: ``(host, port)`` of the sensor; the configuration's IP_NUMBER/PORT when None.
        bind: local address (127.0.0.1, any free port, by default).
        stall_ms: host-stall threshold (ms); half a cycle by default.
        realtime: False runs cycles back to back as soon as the previous one is finished (faster
            than real time when the sensor answers quickly; each reply still has one cycle from
            its telegram's send): for CI and demos.  No host stalls are reported then.
    """

    def __init__(self, ctrl: RSIController, sensor=None, bind=("127.0.0.1", 0), stall_ms: float | None = None,
                 realtime: bool = True):
        self.ctrl = ctrl
        self.realtime = realtime
        self.sensor = sensor or (ctrl.cfg.ip, ctrl.cfg.port)
        self.sock = TimestampedSocket(*bind)
        self.cycle_ns = int(round(ctrl.cycle_s * 1e9))
        self.stall_ns = int((stall_ms if stall_ms is not None else ctrl.cycle_s * 500) * 1e6)
        self.tick = None
        self.t0 = None
        self.latencies_us: list[float] = []
        self.stalls_ms: list[float] = []
        self.proc_us: list[float] = []
        self._pending: list[tuple[bytes, int, tuple]] = []

    def cycle(self) -> CycleResult | None:
        """One cycle on the wall clock; None once RSI has stopped (nothing is sent then)."""
        ctrl = self.ctrl
        if ctrl.stopped:
            return None
        now = time.time_ns()
        if self.tick is None:
            self.tick = self.t0 = now
        if not self.realtime:
            self.tick = min(self.tick, now)
        stall = 0
        if self.realtime and now - self.tick > self.stall_ns:
            stall = now - self.tick
            self.stalls_ms.append(stall / 1e6)
            self.tick = now
        while now < self.tick:
            self.sock.wait((self.tick - now) / 1e9)
            self._pending.extend(self.sock.recv_all())
            now = time.time_ns()
        data = ctrl.telegram()
        if data is None:
            return None
        send_ns = time.time_ns()
        self.sock.sendto(data, self.sensor)
        # the sensor has one full cycle from when the telegram left (on a KR C4 that is the tick;
        # here the send may trail the tick by the twin's own processing, which must not count)
        deadline = send_ns + self.cycle_ns
        ipoc = ctrl.ipoc
        on_time: list[bytes] = []
        late: list[bytes] = []
        latency = math.nan
        for d, ts, _a in self._pending:   # arrived while we waited for the tick: answers to older cycles
            on_time.append(d)
        self._pending = []
        while True:
            got = self.sock.recv_all()
            for d, ts, _a in got:
                if ts <= deadline:
                    on_time.append(d)
                    m = _IPOC_RE.search(d)
                    if m and int(m.group(1)) == ipoc and math.isnan(latency):
                        latency = (ts - send_ns) / 1e3
                else:
                    late.append(d)
                    m = _IPOC_RE.search(d)
                    if m and int(m.group(1)) == ipoc:
                        self.latencies_us.append((ts - send_ns) / 1e3)   # late replies count in the latency too
            if not math.isnan(latency) or late:
                break
            now = time.time_ns()
            if now >= deadline:
                break
            self.sock.wait((deadline - now) / 1e9)
        wake_late = time.time_ns() - deadline
        if self.realtime and math.isnan(latency) and wake_late > self.stall_ns:
            stall = max(stall, wake_late)
            self.stalls_ms.append(wake_late / 1e6)
        t_proc = time.perf_counter()
        res = ctrl.finish_cycle(on_time, late, latency_us=latency, stall_ms=stall / 1e6,
                                t_s=(send_ns - self.t0) / 1e9)
        self.proc_us.append((time.perf_counter() - t_proc) * 1e6)
        if not math.isnan(latency):
            self.latencies_us.append(latency)
        self.tick = self.tick + self.cycle_ns if self.realtime else time.time_ns()
        return res

    def run(self, cycles: int | None = None, duration_s: float | None = None, each=None, until=None) -> dict:
        """Cycle until RSI stops, ``cycles`` cycles or ``duration_s`` passed, or ``until()`` is true.

        ``each(ctrl)`` is called before every cycle (to set the nominal path)."""
        n = 0
        t_end = None if duration_s is None else time.monotonic() + duration_s
        while not self.ctrl.stopped:
            if cycles is not None and n >= cycles:
                break
            if t_end is not None and time.monotonic() >= t_end:
                break
            if until is not None and until():
                break
            if each is not None:
                each(self.ctrl)
            self.cycle()
            n += 1
        return self.summary()

    def summary(self) -> dict:
        """The controller's counts plus latency, host stalls and processing times."""
        s = self.ctrl.summary()
        lat = np.array(self.latencies_us) if self.latencies_us else np.array([math.nan])
        proc = np.array(self.proc_us) if self.proc_us else np.array([math.nan])
        s.update({
            "latency_us_p50": float(np.percentile(lat, 50)), "latency_us_p99": float(np.percentile(lat, 99)),
            "latency_us_max": float(np.max(lat)),
            "host_stalls": len(self.stalls_ms), "host_stall_ms_max": max(self.stalls_ms, default=0.0),
            "host_stall_ms_total": float(sum(self.stalls_ms)),
            "proc_us_p50": float(np.percentile(proc, 50)), "proc_us_p99": float(np.percentile(proc, 99)),
            "kernel_timestamps": self.sock.kernel_stamps,
        })
        return s

    def close(self) -> None:
        self.sock.close()
