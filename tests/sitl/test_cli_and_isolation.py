"""`gcs sitl` / `python -m sitl` argument handling, and the simulator's independence from gcs/."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest

from gcs.cli import build_parser
from sitl.cli import config_from_args, run


def parse(*argv: str):
    return build_parser().parse_args(["sitl", *argv])


def test_every_option_reaches_the_config():
    args = parse(
        "--listen",
        "udpin:127.0.0.1:0",
        "--sysid",
        "7",
        "--autopilot",
        "px4",
        "--home",
        "60,10,5",
        "--loss",
        "0.1",
        "--duplicate",
        "0.02",
        "--reorder",
        "0.03",
        "--latency",
        "100",
        "--bandwidth",
        "5700",
        "--seed",
        "4",
        "--write-mode",
        "atomic",
        "--signing-key",
        "k",
        "--speedup",
        "5",
        "--preload",
        "12",
    )
    cfg = config_from_args(args)
    assert (cfg.listen, cfg.sysid, cfg.autopilot, cfg.home) == (
        "udpin:127.0.0.1:0",
        7,
        "px4",
        (60.0, 10.0, 5.0),
    )
    assert (cfg.loss, cfg.duplicate, cfg.reorder, cfg.latency_ms, cfg.bandwidth) == (
        0.1,
        0.02,
        0.03,
        100.0,
        5700.0,
    )
    assert (cfg.seed, cfg.write_mode, cfg.signing_key, cfg.speedup) == (4, "atomic", "k", 5.0)
    assert cfg.preload == 12


def test_bad_home_is_a_clear_argparse_error(capsys):
    with pytest.raises(SystemExit):
        parse("--home", "60,10")
    assert "--home must be LAT,LON,ALT" in capsys.readouterr().err


def test_bad_value_is_reported_without_traceback(capsys):
    assert run(parse("--loss", "1.5")) == 2
    assert "loss must be a probability" in capsys.readouterr().err


def test_a_preload_past_what_the_store_holds_is_refused(capsys):
    # 100000 items used to kill the loop on the first download (MISSION_COUNT is a uint16)
    assert run(parse("--preload", "100000")) == 2
    assert "preload must be 0 or a mission of 3 to 5000 items, not 100000" in capsys.readouterr().err


def test_bad_listen_port_is_a_sentence_not_a_traceback(capsys):
    assert run(parse("--listen", "tcpin:127.0.0.1:99999")) == 2
    err = capsys.readouterr().err
    assert "listen port must be a number from 0 to 65535" in err and err.strip().endswith(".")
    assert "Traceback" not in err


def test_run_prints_where_it_listens_and_stops_cleanly(capsys):
    stop = threading.Event()
    stop.set()  # returns after the first wait: the server came up, printed and shut down
    assert run(parse("--listen", "tcpin:127.0.0.1:0"), stop=stop) == 0
    out = capsys.readouterr().out
    assert (
        out.startswith("sitl: ardupilot sysid 1 listening on tcpin 127.0.0.1:") and "connect with tcp:" in out
    )


def test_simulator_imports_nothing_from_gcs():
    code = (
        "import sys, sitl, sitl.cli, sitl.radar; "
        "bad = [m for m in sys.modules if m == 'gcs' or m.startswith('gcs.')]; "
        "print(bad); sys.exit(bool(bad))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr


def test_config_can_shorten_the_vehicles_upload_timers():
    from sitl import Sitl, SitlConfig

    sim = Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", mission_resend_s=0.2))
    try:
        assert (sim.missions.timing.request_resend_s, sim.missions.timing.upload_timeout_s) == (0.2, 8.0)
        assert sim.state()["current_seq"] == 1
    finally:
        sim.stop()


@pytest.mark.parametrize("how", ["ctrl-c", "ctrl-c, started as a background job", "sigterm"])
def test_python_m_sitl_runs_until_ctrl_c(how):
    import os
    import signal

    def background_job() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # what a shell does to `cmd &`

    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--listen", "tcpin:127.0.0.1:0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=background_job if "background" in how else None,
    )
    try:
        line = proc.stdout.readline()  # blocks until the server is up
        assert "listening on tcpin 127.0.0.1:" in line
        os.kill(proc.pid, signal.SIGTERM if how == "sigterm" else signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "stopped" in out
