"""Progress fit for a log: into a file or pipe every state is a line of its own (no carriage
returns), a few per phase, and each phase's last state exactly once; on a terminal, redrawn."""

import io
from types import SimpleNamespace

from gcs.commands.flight_status import FlightStatus
from gcs.commands.status_line import StatusLine
from gcs.commands.transfer import Bars


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_into_a_file_lines_are_newline_separated_rate_limited_and_end_on_the_last_state():
    out, clock = io.StringIO(), Clock()
    line = StatusLine(out, every_s=5.0, clock=clock)
    for done in range(101):
        clock.now = done * 0.2  # 20 s in all
        line.show(f"upload mission: {done}/100 items")
    line.end()
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert lines[0] == "upload mission: 0/100 items" and lines[-1] == "upload mission: 100/100 items"
    assert len(lines) == 5  # at 0, 5, 10, 15 and 20 s; the last (at 20 s) not again at the end
    assert len(set(lines)) == len(lines)


def test_the_last_state_is_not_written_twice_when_it_was_just_shown():
    out, clock = io.StringIO(), Clock()
    line = StatusLine(out, every_s=5.0, clock=clock)
    line.show("verify mission: 10/10 items")
    line.end()
    assert out.getvalue().splitlines() == ["verify mission: 10/10 items"]


def test_on_a_terminal_the_line_is_redrawn_in_place():
    out = Terminal()
    line = StatusLine(out)
    line.show("a")
    line.show("b")
    line.end()
    assert out.getvalue() == "\ra\rb\n"


def test_transfer_bars_into_a_file_write_a_few_lines_each_phase_ending_on_its_total(capsys):
    bars = Bars()
    for done in range(1001):
        bars("upload mission", done, 1000)
    for done in range(11):
        bars("verify mission", done, 10)
    bars.close()
    err = capsys.readouterr().err
    assert "\r" not in err
    lines = err.splitlines()
    assert len(lines) < 10  # not one per item
    assert lines.count("upload mission: 1000/1000 items") == 1
    assert lines.count("verify mission: 10/10 items") == 1


def test_disabled_bars_write_nothing(capsys):
    bars = Bars(enabled=False)
    bars("upload mission", 5, 10)
    bars.close()
    assert capsys.readouterr().err == ""


def test_the_flight_status_into_a_log_is_one_line_every_few_seconds_and_the_last_at_the_end():
    out, clock = io.StringIO(), Clock()
    status = FlightStatus(out, every_s=5.0, clock=clock)
    f = SimpleNamespace(vehicle=SimpleNamespace(name="uav1"), pose=None, velocity=(0.0, 0.0), current_seq=0,
                        contacts=[], replans=[])
    status(f)  # no fix yet: nothing to say
    for k in range(60):
        clock.now = k * 0.25
        f.pose, f.velocity, f.current_seq = SimpleNamespace(x=10.0 * k, y=0.0), (20.0, 0.0), 1 + k // 20
        status(f)
    status.done()
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert len(lines) == 4  # at 0, 5 and 10 s, and the last state (14.75 s) once at the end
    assert lines[0].startswith("uav1: item 1  at (    0.0,     0.0) m  20.0 m/s")
    assert lines[-1].startswith("uav1: item 3  at (  590.0,     0.0) m")

