"""``twin rsi serve|client``, ``twin ee serve``, ``twin krl run`` (virtual commissioning).

Nothing heavy is imported at module level; handlers import what they need.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time

from twin.errors import ConfigError

__all__ = ["register"]


def _robot_backend(args):
    from twin.comms.backend import SimRobotBackend
    from twin.sim.robot import Robot

    robot = Robot.cell(tcp=None) if getattr(args, "cell", True) else Robot()
    return SimRobotBackend(robot, flange=args.flange)


def _inputs(specs):
    out = {}
    for s in specs or []:
        n, _, v = s.partition("=")
        try:
            out[int(n)] = v.strip().upper() in ("1", "TRUE", "ON")
        except ValueError:
            raise ConfigError(f"--in {s!r}: use N=1 or N=0 (input number = value)") from None
    return out


def _hostport(text, what):
    from twin.comms.udp import parse_hostport

    try:
        return parse_hostport(text)
    except Exception:
        raise ConfigError(f"{what} {text!r}: use HOST:PORT") from None


@contextlib.contextmanager
def _end_effector(spec, holder):
    """``(link, sim)`` for ``--ee``: sim (in-process), serial (a pty served here), a port, or
    none; the link is closed and the pty's server stopped on leaving."""
    clock = lambda: holder["it"].t if "it" in holder else 0.0  # noqa: E731 - the interpreter's time
    link = sim = srv = None
    if spec == "sim":
        from twin.comms.ee_server import EndEffectorSim

        sim = EndEffectorSim(clock=clock)
    elif spec == "serial":
        from twin.comms.ee_server import EEServer, EndEffectorSim
        from twin.comms.serial_link import EELink

        srv = EEServer(EndEffectorSim(clock=clock)).start()
        link = EELink(srv.path)
    elif spec:
        from twin.comms.serial_link import EELink

        link = EELink(spec)
    try:
        yield link, sim
    finally:
        if link is not None:
            link.close()
        if srv is not None:
            srv.stop()


def _write_rsi_log(logs, path) -> None:
    """The RSI sessions' per-cycle logs of one program, merged into one file."""
    from twin.comms.rsi_log import CycleLog

    merged = CycleLog()
    for lg in logs:
        merged.rows.extend(lg.rows)
    merged.write(path)


def _print(summary, quiet=False):
    print(json.dumps(summary, indent=1, default=str))


def _cmd_rsi_serve(args) -> int:
    from twin.comms.rsi_config import load_rsi_config
    from twin.comms.rsi_controller import RSIController, UDPRunner

    cfg = load_rsi_config(args.config)
    if args.timeout is not None:
        cfg = cfg.with_timeout(args.timeout)
    if args.cycle_ms not in (4, 12):
        raise ConfigError(f"--cycle-ms {args.cycle_ms}: RSI runs at 4 (IPO_FAST) or 12 (IPO) ms")
    sensor = _hostport(args.sensor, "--sensor") if args.sensor else (cfg.ip, cfg.port)
    bind = _hostport(args.bind, "--bind") if args.bind else ("127.0.0.1", 0)
    backend = _robot_backend(args)
    if args.program:
        from twin.comms.krl import KRLInterpreter, load_program, write_trace
        from twin.comms.session import cell_io, rsi_factory

        prog, dat = load_program(args.program)
        logs: list = []
        holder: dict = {}
        with _end_effector(args.ee, holder) as (link, sim):
            it = KRLInterpreter(backend, io=cell_io(link=link, sim=sim), file=prog.file,
                                rsi=rsi_factory(cfg, backend, sensor=sensor, cycle_s=args.cycle_ms / 1000,
                                                realtime=not args.fast, logs=logs,
                                                clock=lambda: it.t))
            holder["it"] = it
            res = it.run(prog, dat, dat_file=prog.dat_file)
        if args.out:
            write_trace(res, args.out)
        if args.log and logs:
            _write_rsi_log(logs, args.log)
        _print({"program": res.summary(), "rsi_sessions": res.rsi})
        return 0
    ctrl = RSIController(cfg, backend, cycle_s=args.cycle_ms / 1000)
    runner = UDPRunner(ctrl, sensor=sensor, bind=bind, realtime=not args.fast)
    print(f"rsi: sending to {sensor[0]}:{sensor[1]} from {runner.sock.address[0]}:{runner.sock.address[1]} "
          f"every {args.cycle_ms} ms, Timeout {cfg.timeout}", file=sys.stderr, flush=True)
    try:
        s = runner.run(cycles=args.cycles, duration_s=args.duration)
    except KeyboardInterrupt:
        s = runner.summary()
        s["interrupted"] = True
    finally:
        runner.close()
    if args.log:
        ctrl.log.write(args.log)
    _print(s)
    return 0


def _cmd_rsi_client(args) -> int:
    from twin.comms.rsi_client import RSIClient, TrackerCorrections, load_corrections
    from twin.comms.rsi_config import load_rsi_config

    cfg = load_rsi_config(args.config)
    spec = args.corrections
    if spec and spec.startswith("tracker:"):
        if args.marker is None or args.planned is None:
            raise ConfigError("--corrections tracker:FILE needs --marker ID and --planned X,Y[,YAW] (m, rad, station frame)")
        try:
            vals = [float(v) for v in args.planned.split(",")]
        except ValueError:
            raise ConfigError(f"--planned {args.planned!r}: use X,Y[,YAW] numbers") from None
        source = TrackerCorrections(spec[len("tracker:"):], args.marker, vals[:2], vals[2] if len(vals) > 2 else 0.0,
                                    ramp_s=args.ramp_s)
    else:
        source = load_corrections(spec)
    bind = _hostport(args.bind, "--bind") if args.bind else (cfg.ip, cfg.port)
    cli = RSIClient(cfg, source, bind=bind, max_step_mm=args.max_step_mm, max_step_deg=args.max_step_deg)
    print(f"rsi client: listening on {cli.address[0]}:{cli.address[1]} ({cfg.sentype}, {cfg.corr_mode})",
          file=sys.stderr, flush=True)
    try:
        s = cli.serve(max_packets=args.packets, duration_s=args.duration, idle_timeout_s=args.idle_timeout or None)
    except KeyboardInterrupt:
        s = cli.summary()
        s["interrupted"] = True
    finally:
        cli.close()
    _print(s)
    return 0


def _cmd_ee_serve(args) -> int:
    from twin.comms.ee_server import EEServer, EndEffectorSim, VacuumModel

    vac = VacuumModel()
    if args.seal is not None:
        vac.set_seal(args.seal)
    if args.leak is not None:
        vac.set_leak(args.leak)
    srv = EEServer(EndEffectorSim(vac, noise=args.noise, seed=args.seed), url=args.url)
    print(srv.path, flush=True)
    try:
        srv.serve_forever(duration_s=args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        srv.unplug()
    st = srv.sim
    print(json.dumps({"punches": st.punches, "events": len(st.events), "rx": st.dec.counters(),
                      "vacuum_pa": round(st.vacuum.vacuum_pa, 1)}), file=sys.stderr)
    return 0


def _cmd_krl_run(args) -> int:
    from twin.comms.krl import KRLInterpreter, load_program, write_trace
    from twin.comms.session import cell_io, rsi_factory

    prog, dat = load_program(args.file, args.dat)   # parse first: a syntax error writes nothing
    backend = _robot_backend(args)
    holder: dict = {}
    rsi = None
    logs: list = []
    if args.rsi_config:
        from twin.comms.rsi_config import load_rsi_config

        cfg = load_rsi_config(args.rsi_config)
        if args.timeout is not None:
            cfg = cfg.with_timeout(args.timeout)
        sensor = _hostport(args.sensor, "--sensor") if args.sensor else (cfg.ip, cfg.port)
        rsi = rsi_factory(cfg, backend, sensor=sensor, cycle_s=args.cycle_ms / 1000, realtime=not args.fast, logs=logs,
                          clock=lambda: holder["it"].t if "it" in holder else 0.0)
    with _end_effector(args.ee, holder) as (link, sim):
        io = cell_io(link=link, sim=sim, inputs=_inputs(args.inputs),
                     operator_delay_s=None if args.no_operator else args.operator_s)
        it = KRLInterpreter(backend, io=io, rsi=rsi, file=prog.file, max_wait_s=args.max_wait)
        it.max_motions = args.max_motions
        holder["it"] = it
        t0 = time.perf_counter()
        res = it.run(prog, dat, dat_file=prog.dat_file)
    out = write_trace(res, args.out)
    if logs:
        _write_rsi_log(logs, out / "rsi.csv")
    s = res.summary()
    s["wall_s"] = round(time.perf_counter() - t0, 3)
    s.pop("events", None)
    _print(s)
    return 0


def _group(sub: argparse._SubParsersAction, name: str, help: str) -> argparse._SubParsersAction:
    """A command group (``twin rsi|ee|krl``): bare, it prints its help; returns its subparsers."""
    g = sub.add_parser(name, help=help)
    g.set_defaults(func=None, _parser=g)
    return g.add_subparsers(dest=f"{name}_command", metavar="COMMAND")


def _robot_opts(p: argparse.ArgumentParser) -> None:
    p.add_argument("--flange", choices=("kuka", "tool0"), default="kuka",
                   help="what $TOOL data is relative to: KUKA's $FLANGE (x out, as a KR C4; default) or the "
                        "model's ROS-I tool0 flange (z out)")


def _rsi_link_opts(p: argparse.ArgumentParser) -> None:
    """The controller side's RSI options (``rsi serve`` and ``krl run --rsi-config``)."""
    p.add_argument("--sensor", help="HOST:PORT of the sensor (default: the file's IP_NUMBER:PORT)")
    p.add_argument("--cycle-ms", type=int, default=4, help="4 (IPO_FAST, default) or 12 (IPO)")
    p.add_argument("--timeout", type=int, default=None,
                   help="late cycles in a row before RSI stops (default: the file's, else 100)")
    p.add_argument("--fast", action="store_true", help="RSI cycles back to back, not on the wall clock (CI)")


def register(sub: argparse._SubParsersAction) -> None:
    from twin.cli import common

    rs = _group(sub, "rsi", "KUKA RSI: the virtual controller and the sensor side")
    p = rs.add_parser("serve", parents=[common()], help="the virtual KR C4 controller driving the MuJoCo robot")
    p.add_argument("--config", required=True, help="RSI Ethernet configuration XML")
    p.add_argument("--program", help="run this KRL .src (RSI active between RSI_ON and RSI_OFF)")
    p.add_argument("--out", help="with --program: trace directory")
    p.add_argument("--ee", default="sim", help="with --program: end effector (sim, serial, a port/URL, '' for none)")
    p.add_argument("--bind", help="local HOST:PORT (default 127.0.0.1, any port)")
    p.add_argument("--cycles", type=int, default=None, help="stop after this many cycles")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--log", help="per-cycle log, .csv (or .parquet with pyarrow)")
    _rsi_link_opts(p)
    _robot_opts(p)
    p.set_defaults(func=_cmd_rsi_serve)
    p = rs.add_parser("client", parents=[common()], help="the RSI sensor (cell PC side)")
    p.add_argument("--config", required=True, help="RSI Ethernet configuration XML")
    p.add_argument("--corrections", default="zero",
                   help="zero, a CSV/JSON table (t_s, X..C in mm/deg), or tracker:RECOGNISED.json")
    p.add_argument("--marker", type=int, help="with tracker: the piece's marker id")
    p.add_argument("--planned", help="with tracker: planned marker X,Y[,YAW] in the station frame (m, rad)")
    p.add_argument("--ramp-s", type=float, default=1.0, help="with tracker: blend the offset in over this time")
    p.add_argument("--bind", help="HOST:PORT to listen on (default: the file's IP_NUMBER:PORT)")
    p.add_argument("--max-step-mm", type=float, default=0.05, help="largest RKorr X/Y/Z increment per cycle (relative mode)")
    p.add_argument("--max-step-deg", type=float, default=0.01, help="largest RKorr A/B/C increment per cycle (relative mode)")
    p.add_argument("--packets", type=int, default=None)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--idle-timeout", type=float, default=5.0,
                   help="stop when nothing arrives for this long after the first packet (0: never; Ctrl-C ends it)")
    p.set_defaults(func=_cmd_rsi_client)

    es = _group(sub, "ee", "the simulated end effector on a serial port")
    p = es.add_parser("serve", parents=[common()], help="serve on a pty (prints its path) or socket://127.0.0.1:PORT")
    p.add_argument("--url", default="pty")
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--seal", type=float, default=None, help="lip contact fraction 0..1 (1: sealed)")
    p.add_argument("--leak", type=float, default=None, help="seal leak conductance, m^3/(s Pa)")
    p.add_argument("--noise", type=float, default=0.0, help="probability per reply byte of corruption")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_ee_serve)

    ks = _group(sub, "krl", "run KRL programs in the twin")
    p = ks.add_parser("run", parents=[common()], help="interpret a .src on the MuJoCo robot")
    p.add_argument("file", help="the .src")
    p.add_argument("--dat", help="the .dat (default: next to the .src)")
    p.add_argument("--out", required=True, help="trace directory (joints.csv, io.csv, run.json, rsi.csv)")
    p.add_argument("--ee", default="sim", help="end effector: sim (in-process), serial (a pty served here), "
                                               "a port/URL of a running `twin ee serve`, or '' for none")
    p.add_argument("--in", dest="inputs", action="append", help="constant input N=1|0 (repeatable)")
    p.add_argument("--operator-s", type=float, default=1.0, help="simulated operator confirms $IN[2] after this")
    p.add_argument("--no-operator", action="store_true")
    p.add_argument("--max-wait", type=float, default=30.0, help="longest WAIT FOR (simulated s)")
    p.add_argument("--max-motions", type=int, default=None, help="stop cleanly before motion N+1 (reported as truncated)")
    p.add_argument("--rsi-config", help="RSI configuration: RSI_ON talks to a sensor over UDP")
    _rsi_link_opts(p)
    _robot_opts(p)
    p.set_defaults(func=_cmd_krl_run)
