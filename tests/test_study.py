"""hem study: the study file, design quantities, designs, responses, resuming, failures, optimisation.

Variants run in this process (the serial executor) on small sweeps; the linearised model
(`linear: true`, its closed form) where the test is about the design, not the orbit solver.
The executors and the Dask cluster are tested in test_study_dask.py.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from helpers import LINEAR, MOUNT, SPEC, SWEEPS, results, write_study


def run(path, out):
    from hem_cli.study.executors import SerialExecutor
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import run_study

    study = load_study(str(path))
    return study, run_study(study, out, SerialExecutor())





# (drawings as design quantities, through hem fe track and hem fe decoupler: test_study_drawings.py)


# ------------------------------------------------------------------ the study file


@pytest.mark.parametrize("body, message", [
    ("variables: {inertia_track.Ii: '1e6:2e6'}\ndesign: {method: lhs, n: 4, seed: 1}\n", "has no unit"),
    ("variables: {inertia_track.Iii: '1e6:2e6 kg/m^4'}\ndesign: {method: lhs, n: 4, seed: 1}\n", "did you mean 'inertia_track.Ii'"),
    ("variables: {inertia_track.Ii: '1e6:2e6 N/m'}\ndesign: {method: lhs, n: 4, seed: 1}\n", "has dimension"),
    ("variables: {inertia_track.Ii: '1e6:2e6 kg/m^4'}\ndesign: {method: sobol, n: 6, seed: 1}\n", "not a power of 2"),
    ("variables: {inertia_track.Ii: '1e6:2e6 kg/m^4'}\ndesign: {method: lhs, n: 4}\n", "reproducible"),
    ("variables: {inertia_track.length: '90:130 mm'}\ndesign: {method: lhs, n: 4, seed: 1}\n", "geometry.inertia_track"),
    ("variables: {inertia_track.Ii: '1e6:2e6 kg/m^4'}\ndesign: {method: optimise, n: 4, seed: 1, objectives: [kd@9Hz max]}\n",
     "not a response"),
    ("variables: {inertia_track.Ii: '1e6:2e6 kg/m^4'}\ndesign: {method: lhs, n: 4, seed: 1}\ndesgin: 1\n", "unknown key"),
])
def test_bad_study_files_are_refused_and_nothing_is_written(tmp_path, run, body, message):
    path = write_study(tmp_path, SWEEPS + f"spec: {SPEC}\n" + body)
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert r.exit_code == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines[0].startswith("hem: error: ") and message in r.stderr
    assert len(lines) <= 2
    assert not (tmp_path / "out").exists()


def test_an_output_folder_of_other_files_is_refused(tmp_path, run):
    path = write_study(tmp_path, LINEAR + "variables: {rubber.Kr: '350:450 N/mm'}\ndesign: {method: lhs, n: 2, seed: 1}\n")
    r = run(["study", path, "--out", tmp_path, "--executor", "serial"])  # holds the study file itself
    assert r.exit_code == 3 and "--out" in r.stderr


# ------------------------------------------------------------------ designs


def test_factorial_and_latin_hypercube_cover_the_ranges(tmp_path):
    from hem_cli.study.designs import sample
    from hem_cli.study.file import load_study

    path = write_study(tmp_path, LINEAR + """variables:
  rubber.Kr: {range: "300:500 N/mm", levels: 3}
  inertia_track.Ri1: {range: "5e7:2e8 N*s/m^5", scale: log}
design: {method: factorial, levels: 2}
""")
    s = sample(load_study(str(path)))
    assert s.values.shape == (6, 2)
    assert sorted(set(s.values[:, 0])) == pytest.approx([3e5, 4e5, 5e5])
    assert sorted(set(s.values[:, 1])) == pytest.approx([5e7, 2e8])
    path.write_text(path.read_text().replace("design: {method: factorial, levels: 2}", "design: {method: lhs, n: 10, seed: 3}")
                    .replace('{range: "300:500 N/mm", levels: 3}', '"300:500 N/mm"'))  # levels: a factorial's only
    s = sample(load_study(str(path)))
    for j in range(2):  # one point in each tenth of every axis
        assert sorted(np.floor(s.unit[:, j] * 10).astype(int)) == list(range(10))
    assert np.all(s.values[:, 1] >= 5e7) and np.all(s.values[:, 1] <= 2e8)


def test_uncertainty_draws_have_the_sets_standard_errors_and_correlations(tmp_path):
    from hem_cli.params import load_params
    from hem_cli.study.designs import sample
    from hem_cli.study.file import load_study

    path = write_study(tmp_path, SWEEPS + """variables: {inertia_track.Ii: stderr, inertia_track.Ri1: stderr, inertia_track.Ri2: stderr, rubber.Kr: stderr}
design: {method: uncertainty, n: 4000, seed: 2}
""")
    study = load_study(str(path))
    x = sample(study).values
    base = load_params(MOUNT)
    stored = base.provenance["identify-inertia-track-1"]["quality"]["correlation"]  # Ii, Ri1, Ri2 in that order
    R = np.corrcoef(x.T)
    assert R[1, 2] == pytest.approx(stored[1][2], abs=0.01)  # -0.946
    assert R[0, 2] == pytest.approx(stored[0][2], abs=0.04)
    assert abs(R[0, 3]) < 0.05  # Kr comes from another record: independent
    for j, key in enumerate(study.names):
        assert x[:, j].mean() == pytest.approx(base.value(key), abs=4 * base.entries[key].stderr / math.sqrt(4000))
        assert x[:, j].std() == pytest.approx(base.entries[key].stderr, rel=0.05)


# ------------------------------------------------------------------ responses, outputs, the CLI


def test_the_studys_responses_are_what_hem_sweep_and_hem_check_give(tmp_path, run):
    path = write_study(tmp_path, SWEEPS + f"spec: {SPEC}\nresponses: {{kd_at: [100Hz]}}\n" + """variables:
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
  rubber.Br: "300:600 N*s/m"
design: {method: lhs, n: 3, seed: 5}
""")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    table = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv", dtype={"error": str}).fillna({"error": ""})
    pd.testing.assert_frame_equal(csv, table, check_dtype=False, rtol=1e-9)  # the CSV has 10 digits
    assert list(table["variant"]) == [0, 1, 2] and set(table["status"]) == {"ok"}
    assert (table["n_centred"] + table["n_off-centre"] + table["n_drifting"] + table["n_non-periodic"]
            + table["n_unknown"] == 16).all()
    best = table.set_index("variant").loc[int(table["min_margin [-]"].idxmax())]  # best-1.yaml is the best variant
    sweeps = []
    for k, argv in enumerate((["--freq", "1:50", "--points", "8", "--amplitude", "1mm"],
                              ["--freq", "20:200", "--points", "8", "--amplitude", "0.1mm"]), start=1):
        csv = tmp_path / f"best-sweep-{k}.csv"
        assert run(["sweep", out / "best-1.yaml", *argv, "-o", csv]).exit_code == 0
        sweeps.append(csv)
    checked = run(["check", *sweeps, "--spec", SPEC, "--format", "json"])
    assert checked.exit_code in (0, 4)
    for t in json.loads(checked.stdout):
        unit = {"peak-loss-angle-1mm": 1.0, "kd-100hz-0.1mm": 1e-3, "kd-1hz-1mm": 1.0}[t["target"]]
        column = [c for c in table.columns if c.startswith(f"margin:{t['target']} ")][0]
        assert best[column] == pytest.approx(t["margin"] * unit, rel=1e-7)  # the sweep CSVs have 10 digits
    s1 = pd.read_csv(sweeps[0], comment="#")
    assert best["peak_loss_angle@1mm [deg]"] >= s1["loss_angle [deg]"].max() - 1e-9  # refined between points
    assert best["peak_loss_angle@1mm [deg]"] < s1["loss_angle [deg]"].max() + 1.0
    s2 = pd.read_csv(sweeps[1], comment="#")
    f, kd = s2["frequency [Hz]"].to_numpy(), s2["K_dyn [N/mm]"].to_numpy()
    assert best["kd@100Hz@0.1mm [N/mm]"] == pytest.approx(np.interp(np.log(100), np.log(f), kd), rel=1e-8)
    curves = pd.read_parquet(out / "curves.parquet")
    mine = curves[(curves["variant"] == best.name) & (curves["sweep"] == 1)]
    assert mine["K_dyn [N/mm]"].to_numpy() == pytest.approx(s1["K_dyn [N/mm]"].to_numpy(), rel=1e-8)
    report = (out / "report.md").read_text()
    assert "hem sweep" in report and "hem check" in report and "best-1.yaml" in report
    assert (out / "scatter.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_rerun_skips_finished_variants_and_a_cut_journal_loses_only_the_cut_rows(tmp_path):
    from hem_cli.study.executors import SerialExecutor
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import JOURNAL, run_study

    path = write_study(tmp_path, SWEEPS + """variables: {rubber.Kr: "350:450 N/mm"}
design: {method: lhs, n: 4, seed: 1}
""")
    out = tmp_path / "out"
    study, first = run(path, out)
    assert first.ran == 5 and first.reused == 0  # 4 variants and the base design
    again = run_study(study, out, SerialExecutor())
    assert again.ran == 0 and again.reused == 5
    journal = out / JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])  # two rows kept, a third cut mid-write (a kill)
    resumed = run_study(load_study(str(path)), out, SerialExecutor())
    assert resumed.ran == 3 and resumed.reused == 2
    pd.testing.assert_frame_equal(results(study, resumed.rows), results(study, first.rows))
    path.write_text(path.read_text().replace("seed: 1", "seed: 2"))  # another study: its folder is refused
    from hem_cli.errors import InputError

    with pytest.raises(InputError, match="another study"):
        run_study(load_study(str(path)), out, SerialExecutor())


def test_a_failing_variant_is_a_row_with_its_error(tmp_path, run):
    path = write_study(tmp_path, LINEAR + """variables: {chamber.C1: {range: "-1e5:2e5 mm^5/N", levels: 4}}
design: {method: factorial}
""")
    r = run(["study", path, "--out", tmp_path / "out", "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    table = pd.read_csv(tmp_path / "out" / "results.csv")
    failed = table[table["status"] == "failed"]
    assert list(failed["chamber.C1 [m^5/N]"] <= 0) == [True] * len(failed) and len(failed) == 2
    assert failed["error"].str.contains("C1").all()
    assert table[table["status"] == "ok"]["peak_loss_angle@1mm [deg]"].notna().all()
    assert "2 of 4 variants failed" in r.stderr


@pytest.mark.slow
def test_saltelli_indices_find_what_moves_the_loss_angle_and_what_cannot(tmp_path, run):
    # (a variable that cannot move anything, rubber.Ks here, is refused: test_hostile_study.py)
    path = write_study(tmp_path, LINEAR + """variables:
  inertia_track.Ii: "1.5e6:2.3e6 kg/m^4"
  chamber.C2: "1e8:2e8 mm^5/N"
design: {method: saltelli, n: 64, seed: 4}
""")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    ix = pd.read_csv(out / "sensitivity.csv")
    peak = ix[ix["response"] == "peak_loss_angle@1mm"].set_index("variable")
    assert peak.loc["inertia_track.Ii", "ST"] > 0.1
    notch = ix[ix["response"] == "notch_frequency@1mm"].set_index("variable")
    assert notch.loc["inertia_track.Ii", "S1"] > 0.8  # the track's resonance: f ~ 1 / sqrt(Ii C1 C2 / (C1 + C2))
    assert notch.loc["chamber.C2", "ST"] < 0.05  # C2 = 1000 C1: the series compliance is C1's
    assert (out / "sensitivity.png").exists()
    assert "What moves the responses" in (out / "report.md").read_text()


@pytest.mark.slow
def test_uncertainty_bands_hold_the_base_curve(tmp_path, run):
    from hem_cli.core.sweep import sweep
    from hem_cli.params import load_params, lp_params

    path = write_study(tmp_path, LINEAR + "design: {method: uncertainty, n: 40, seed: 7}\n")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    curves = pd.read_parquet(out / "curves.parquet")
    part = curves[curves["sweep"] == 1]
    q = part.groupby("frequency [Hz]")["K_dyn [N/mm]"].quantile([0.05, 0.95]).unstack()
    base = sweep(lp_params(load_params(MOUNT)), q.index.to_numpy(), [1e-3], linear=True)
    assert np.all(q[0.05].to_numpy() <= base.K_dyn / 1e3 + 1e-9) and np.all(base.K_dyn / 1e3 <= q[0.95].to_numpy() + 1e-9)
    assert (q[0.95] > q[0.05]).all()
    assert (out / "bands.png").exists()


def test_optimisation_beats_the_base_design_and_its_best_passes_hem_check(tmp_path, run):
    spec = tmp_path / "spec.yaml"
    spec.write_text("spec: hem.spec/1\ntargets:\n"
                    "  kd-1hz-1mm: {quantity: K_dyn, at: 1Hz, amplitude: 1mm, target: 440 N/mm, tolerance: 10%}\n"
                    "  kd-100hz-0.1mm: {quantity: K_dyn, at: 100Hz, amplitude: 0.1mm, max: 1100 N/mm}\n")
    path = write_study(tmp_path, LINEAR.replace("points: 15", "points: 30") + f"spec: {spec}\n" + """variables:
  rubber.Kr: "350:480 N/mm"
  chamber.C1: "1.2e5:2e5 mm^5/N"
design: {method: optimise, n: 8, generations: 4, seed: 3}
""")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 8 * 5  # the first population and 4 generations
    best = table.loc[table["min_margin [-]"].idxmax()]
    first = table[table["variant"] < 8]["min_margin [-]"].max()
    assert best["min_margin [-]"] >= first
    report = (out / "report.md").read_text()
    base = float(report.split("worst relative margin (min_margin) on")[1].split(": ")[1].split(".\n")[0])
    assert best["min_margin [-]"] > base
    sweeps = []
    for k, argv in enumerate((["--freq", "1:50", "--points", "30", "--amplitude", "1mm", "--linear"],
                              ["--freq", "20:200", "--points", "30", "--amplitude", "0.1mm", "--linear"]), start=1):
        sweeps.append(tmp_path / f"s{k}.csv")
        assert run(["sweep", out / "best-1.yaml", *argv, "-o", sweeps[-1]]).exit_code == 0
    checked = run(["check", *sweeps, "--spec", spec, "--format", "json"])
    assert checked.exit_code == 0, checked.stderr
    margins = {t["target"]: t["margin"] for t in json.loads(checked.stdout)}
    assert min(margins["kd-1hz-1mm"], margins["kd-100hz-0.1mm"] / 1.1e6) == pytest.approx(best["min_margin [-]"], rel=1e-7)


def test_nsga2_returns_a_pareto_set_no_evaluated_design_dominates(tmp_path, run):
    path = write_study(tmp_path, LINEAR + f"spec: {SPEC}\nresponses: {{kd_at: [100Hz]}}\n" + """variables:
  inertia_track.Ii: "1.5e6:2.5e6 kg/m^4"
  inertia_track.Ri1: "5e7:2e8 N*s/m^5"
design:
  method: optimise
  n: 8
  generations: 3
  seed: 1
  objectives: [peak_loss_angle@1mm max, kd@100Hz@0.1mm min]
  constraints: [margin:kd-1hz-1mm]
""")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial"])
    assert r.exit_code == 0, r.stderr
    table = pd.read_parquet(out / "results.parquet")
    feasible = table[table["margin:kd-1hz-1mm [-]"] >= 0]
    a, b = feasible["peak_loss_angle@1mm [deg]"].to_numpy(), feasible["kd@100Hz@0.1mm [N/mm]"].to_numpy()
    bests = sorted(out.glob("best-*.yaml"))
    assert bests and (out / "pareto.png").exists()
    from hem_cli.params import load_params

    for file in bests:
        pset = load_params(file)
        row = feasible[(feasible["inertia_track.Ii [kg/m^4]"] == pset.value("inertia_track.Ii"))
                       & (feasible["inertia_track.Ri1 [N*s/m^5]"] == pset.value("inertia_track.Ri1"))].iloc[0]
        x, y = row["peak_loss_angle@1mm [deg]"], row["kd@100Hz@0.1mm [N/mm]"]
        assert not np.any((a >= x) & (b <= y) & ((a > x) | (b < y)))  # nothing evaluated is better in both


def test_a_pipeline_config_as_base_gives_its_set_sweeps_and_spec(tmp_path, run):
    shutil.copy(MOUNT, tmp_path / "mount.yaml")
    (tmp_path / "pipeline.yaml").write_text(
        "pipeline: hem.pipeline/1\nparams: mount.yaml\nsweeps:\n"
        '  - {freq: "1:50", points: 6, amplitude: 1mm, linear: true}\n'
        '  - {freq: "20:200", points: 6, amplitude: 0.1mm, linear: true}\n'
        f"spec: {SPEC}\n")
    path = tmp_path / "study.yaml"
    path.write_text("study: hem.study/1\nbase: pipeline.yaml\nvariables: {inertia_track.length: '90:130 mm'}\n"
                    f"geometry: {{inertia_track: {{drawing: {ROOT / 'configs' / 'example-track.yaml'}, at: 10Hz}}}}\n"
                    "design: {method: lhs, n: 2, seed: 1}\n")
    out = tmp_path / "out"
    r = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])
    assert r.exit_code == 0, r.stderr
    from hem_cli.params import load_params

    made = load_params(out / "base" / "mount.yaml")  # the pipeline's set (no steps: the starting set)
    assert made.value("inertia_track.Ii") == load_params(MOUNT).value("inertia_track.Ii")
    table = pd.read_parquet(out / "results.parquet")
    assert "margin:kd-100hz-0.1mm [N/mm]" in table.columns  # the pipeline's spec
    assert (table["n_centred"] == 12).all()  # its two 6-point sweeps
    again = run(["study", path, "--out", out, "--executor", "serial", "--no-plots"])  # resumes: no pipeline run
    assert again.exit_code == 0 and "making the base set" not in again.stderr and "0 run, 3 from the journal" in again.stderr


def test_the_manuals_study_file_reads(tmp_path):
    import re

    from hem_cli.study.file import load_study

    text = re.search(r"```yaml\n(study: hem\.study/1.*?)```", (ROOT / "docs" / "studies.md").read_text(), re.S).group(1)
    text = text.replace("base: ../out/mount.yaml", f"base: {MOUNT}").replace("spec: example-spec.yaml", f"spec: {SPEC}")
    text = text.replace("inertia_track: example-track.yaml", f"inertia_track: {ROOT / 'configs' / 'example-track.yaml'}")
    (tmp_path / "study.yaml").write_text(text)
    study = load_study(str(tmp_path / "study.yaml"))
    assert study.names == ("inertia_track.length", "chamber.C1", "decoupler.gap", "rubber.Kr")
    assert [v.kind for v in study.variables] == ["geometry", "parameter", "parameter", "parameter"]
    assert study.scheduler == "tcp://head:8786" and study.batch == 8 and study.design.n == 256
