"""The IPOPT driver's live line (issue 21 item 4): one line per iteration on the given
progress object, the final status, and where the IPOPT log is."""

from __future__ import annotations

import io

import numpy as np

from repro.motion import ipopt, problem
from repro.motion.transcription import Transcription
from repro.peers import problems
from repro.results.progress import SolveProgress
from repro.studies import _peer_core


def test_live_line_reports_iterations_status_and_log(tmp_path):
    prob = problems.get("arm2")
    sc = _peer_core.peer_scenario(prob, "taylor", 4, 2, "mid")
    pb = problem.build(sc)
    tr = Transcription(pb)
    out = io.StringIO()
    log = tmp_path / "ipopt.log"
    live = SolveProgress("peer arm2", log_file=log, enabled=True, stream=out,
                         min_interval=0.0)
    sol = ipopt.solve(tr, tr.x_of(pb.x0), sc.solver, log=log, live=live)
    text = out.getvalue()
    assert f"IPOPT log: {log}" in text.splitlines()[0]
    # one callback per IPOPT iteration (iteration 0 included)
    assert live.iterations == sol.iterations
    assert text.rstrip().endswith(sol.status)
    # the infeasibility shown at the end is the solution's: within IPOPT's tolerance
    _, obj, pr, _, _ = live.last
    assert pr is not None and pr <= 1e-6
    assert np.isfinite(obj)
