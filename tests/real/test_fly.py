"""`gcs fly` on the real ArduPlane: plan, upload, arm, AUTO, follow the mission and see its end.

The search ends in a landing, which ArduPlane never reports reached: the flight ends when the plane
disarms on its landing item. Its own vehicle at speed-up 10, standing at the scenario's home.
"""

from __future__ import annotations

import json
from pathlib import Path

from gcs.cli import main
from tests.real.autopilots import arduplane

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SPIRAL_HOME = (67.28, 14.40, 0.0, 0.0)  # scenarios/search_spiral.toml [home], plane pointing north


def test_fly_a_search_from_take_off_to_landing_on_arduplane(tmp_path, capsys):
    log = tmp_path / "flight.jsonl"
    with arduplane(4, tmp_path, home=SPIRAL_HOME) as vehicle:
        code = main(["fly", str(SCENARIOS / "search_spiral.toml"), "--connect", vehicle.connect_url,
                     "--arm", "--timeout", "240", "--log", str(log), "--state-dir", str(tmp_path / "s")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "Flight complete" in out
    events = [json.loads(line) for line in log.read_text().splitlines()]
    kinds = [e["type"] for e in events]
    # the order an operator would see: on the ground, armed, AUTO, items flown, landed
    assert kinds.index("arm") < kinds.index("armed") < kinds.index("disarmed", kinds.index("armed"))
    assert {"mode": "AUTO", "source": "vehicle"}.items() <= next(
        e for e in events if e["type"] == "mode" and e.get("mode") == "AUTO" and "source" in e).items()
    currents = [e["current"] for e in events if e["type"] == "progress"]
    assert currents == sorted(currents) and len(currents) > 20  # items flown one after another
    reached = [e["seq"] for e in events if e["type"] == "reached"]
    assert len(reached) > 20
    complete = next(e for e in events if e["type"] == "complete")
    assert complete["why"].startswith("landed: disarmed on item")
    assert int(complete["why"].split("item ")[1].split(",")[0]) == max(currents)
