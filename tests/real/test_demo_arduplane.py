"""`gcs demo --arduplane`: the figure 4.10 case flown on ArduPilot's own ArduPlane SITL.

What is checked is that the demo really runs there: plan, upload, arm, AUTO, contacts from the
radar model swept at the position the plane reports, re-plans, a track in the right place and a
picture. Whether the real plane stays clear of the obstacles is not asserted: its take-off and
tracking are what issue 16 is about, and the summary says the clearance either way.
"""

from __future__ import annotations

import json
import math

from gcs.demo import run_demo, summary
from tests.real.autopilots import binary


def test_the_demo_flies_on_real_arduplane_with_contacts_from_its_reported_position(tmp_path):
    d = run_demo(out_dir=tmp_path, speedup=5.0, arduplane=binary("GCS_ARDUPLANE"))
    events = [json.loads(line) for line in d.flight_log.read_text().splitlines()]
    kinds = {e["type"] for e in events}
    assert {"upload", "arm", "mode", "contact", "replan"} <= kinds, kinds
    assert all(e["ok"] for e in events if e["type"] == "upload")
    assert any(e["type"] == "mode" and e.get("mode") == "AUTO" for e in events)
    assert {c.id for c, _where in d.flight.flight.contacts} >= {"radar:0"}
    # The plane really flew: a track of hundreds of metres, all of it near home (no fix taken
    # from before its EKF had an origin).
    length = sum(math.dist(a, b) for a, b in zip(d.true_track, d.true_track[1:], strict=False))
    assert length > 250.0 and max(math.hypot(*p) for p in d.true_track) < 2000.0
    assert d.sitl_log is None and math.isfinite(d.min_clearance_m)
    assert (tmp_path / "arduplane" / "console.log").stat().st_size > 0
    assert d.png.stat().st_size > 20_000
    text = summary(d)
    assert "on real ArduPlane SITL" in text and "Reported track" in text
