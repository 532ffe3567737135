"""wsrl.api on hand-made curves: another code base's columns in, the study's metrics, summary and findings out,
and a clear error for what a frame lacks."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from helpers import REPO
from wsrl import api

POLICY_START = 20


def cleanrl_like(method: str, dip: float, seeds=range(4), start=100.0, final=120.0) -> pd.DataFrame:
    """A CleanRL-style log: global_step and episodic_return per evaluation, one run per seed."""
    steps = np.arange(0, 101, 10)
    rows = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        shape = np.where(steps <= POLICY_START, start, np.where(steps == 30, start - dip, final))
        noise = np.where(steps <= POLICY_START, 0.0, rng.normal(0, 1, steps.size))
        rows += [{"global_step": s, "episodic_return": r, "run_seed": seed, "method": method}
                 for s, r in zip(steps, shape + noise)]
    return pd.DataFrame(rows)


def test_run_metrics_of_another_code_bases_curves_are_the_hand_computed_ones():
    frame = cleanrl_like("ws_td3", dip=60)
    curves = api.prepare_curves(frame, step="global_step", return_="episodic_return", seed="run_seed")
    runs = api.run_metrics(curves, POLICY_START)
    assert len(runs) == 4 and set(runs["method"]) == {"ws_td3"} and runs["expert_level"].eq("none").all()
    for seed, run in frame.groupby("run_seed"):
        r = run["episodic_return"].to_numpy()
        row = runs[runs["seed"] == seed].iloc[0]
        assert row["max_drop"] == pytest.approx(r.min() - r[0]) and row["max_performance"] == pytest.approx(r.max())
        assert row["final_performance"] == pytest.approx(r[-3:].mean()) and row["initial_return"] == r[0]
        assert row["policy_start"] == POLICY_START
        # dip area: the mean shortfall below R_0 over the evaluations after the policy start (steps > it)
        after = run["global_step"].to_numpy() > POLICY_START
        assert row["dip_area"] == pytest.approx(np.maximum(0.0, r[0] - r[after]).mean())
    summary = api.summarise(curves, POLICY_START)
    mean = frame.groupby("global_step")["episodic_return"].mean().to_numpy()
    assert len(summary) == 1 and summary["max_drop"].iloc[0] == pytest.approx(mean.min() - mean[0])
    assert summary["max_drop_ci_low"].iloc[0] < summary["max_drop"].iloc[0] < summary["max_drop_ci_high"].iloc[0]


def test_findings_of_hand_made_curves_read_the_claims_of_the_methods_they_name():
    frame = pd.concat([cleanrl_like("ws_td3", dip=60), cleanrl_like("ws_td3_q", dip=3)])
    curves = api.prepare_curves(frame, step="global_step", return_="episodic_return", seed="run_seed")
    table = api.findings(curves, POLICY_START)
    verdicts = table[table["scope"] == "claim"].set_index("claim")["verdict"]
    assert verdicts["a"] == "supported" and verdicts["b1"] == "supported"  # a 60% dip, 95% of it removed


def test_what_a_frame_lacks_is_named():
    frame = cleanrl_like("ws_td3", dip=60)
    with pytest.raises(api.CurveError, match="lacks 'step' \\(the step\\), 'return_mean' \\(the return_mean\\)"):
        api.prepare_curves(frame.drop(columns="method"), seed="run_seed")
    with pytest.raises(api.CurveError, match="'method' \\(or give method="):
        api.prepare_curves(frame.drop(columns="method"), step="global_step", return_="episodic_return",
                           seed="run_seed")
    nan = frame.assign(episodic_return=frame["episodic_return"].where(frame.index != 5))
    with pytest.raises(api.CurveError, match="every return must be a finite number \\(row 5"):
        api.prepare_curves(nan, step="global_step", return_="episodic_return", seed="run_seed")
    twice = pd.concat([frame, frame.iloc[[0]]])
    with pytest.raises(api.CurveError, match="has two rows at step 0"):
        api.prepare_curves(twice, step="global_step", return_="episodic_return", seed="run_seed")
    with pytest.raises(api.CurveError, match="not a curve table \\(it lacks .*diverged_at"):
        api.run_metrics(frame, POLICY_START)  # the frame itself, not prepared: it was a KeyError: 'diverged_at'
    curves = api.prepare_curves(frame.assign(method="my_td3"), step="global_step", return_="episodic_return",
                                seed="run_seed")
    assert len(api.run_metrics(curves, {"my_td3": POLICY_START})) == 4  # any name for the metrics
    with pytest.raises(api.CurveError, match="method\\(s\\) my_td3 are not the study's"):
        api.findings(curves, POLICY_START)
    with pytest.raises(api.CurveError, match="policy_start has no step for method\\(s\\) my_td3"):
        api.run_metrics(curves, {"ws_td3": POLICY_START})
    floats = frame.assign(run_seed=frame["run_seed"] + 0.5)
    with pytest.raises(api.CurveError, match="seeds must be whole numbers"):
        api.prepare_curves(floats, step="global_step", return_="episodic_return", seed="run_seed")
    # episode-end logs: each seed's own steps, none shared, so there is no mean curve to read
    staggered = frame.assign(global_step=frame["global_step"] + frame["run_seed"])
    curves = api.prepare_curves(staggered, step="global_step", return_="episodic_return", seed="run_seed")
    with pytest.raises(api.CurveError, match="share 0 evaluation step\\(s\\)"):
        api.summarise(curves, POLICY_START)



@pytest.mark.study
def test_the_example_notebook_runs_on_a_built_study(smoke_study, monkeypatch):
    """examples/analyse_a_study.ipynb, executed top to bottom (nbclient) on the smoke study: no cell fails, the
    verdict table and the hand-made curve's claims are in its outputs, and its figure is drawn."""
    import nbclient
    import nbformat

    notebook = nbformat.read(REPO / "examples" / "analyse_a_study.ipynb", as_version=4)
    monkeypatch.setenv("WSRL_STUDY", str(smoke_study))
    nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(REPO / "examples")}}).execute()
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "\n".join(str(o.get("data", {}).get("text/plain", o.get("text", ""))) for o in outputs)
    assert "verdict" in text and ("supported" in text or "inconclusive" in text)
    assert any("image/png" in o.get("data", {}) for o in outputs)
    assert "ccl_pqd" in text and "max_drop" in text
