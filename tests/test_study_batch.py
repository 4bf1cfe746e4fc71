"""A study's batch of variants solved as one (`variant.run_batch`, `core.sweep.sweep_stacked`):
the same numbers as the variants one by one (`run_variant`, `sweep`), on the study fixture and on
seeded family mounts (hem_cli.synthetic.family) whose sweeps have points the marched test
answers; a variant that fails in a batch fails alone; sets of other structures are refused."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

from conftest import ROOT

MOUNT = ROOT / "tests" / "fixtures" / "study-mount.yaml"


def same_sweep(a, b):
    """Two SweepResults agree: every float array within 1e-6 relative (in practice equal: every
    decision of the solver is a point's or its sweep line's), the rest equal."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray) and x.dtype.kind in "fc":
            np.testing.assert_allclose(y, x, rtol=1e-6, atol=0, equal_nan=True, err_msg=f.name)
        elif isinstance(x, np.ndarray):
            assert np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


def test_stacked_family_sweeps_equal_one_by_one():
    """Three stop-law family mounts (different gaps, Ap, E; all with the plate on its stop at
    most points): their sweeps stacked equal them swept alone, the point of mount 13 of 20 that
    the marched test answers (non-periodic) included."""
    from hem_cli.core.sweep import sweep, sweep_stacked
    from hem_cli.synthetic.family import family

    mounts = family(20, "stop")
    f = np.geomspace(4, 40, 6)
    items = [(mounts[k], f, [1e-3, 2e-4]) for k in (13, 7, 12)]
    alone = [sweep(*it) for it in items]
    stacked = sweep_stacked(items)
    assert len({p.decoupler.gap for p, _, _ in items}) == 3
    for a, b in zip(alone, stacked):
        same_sweep(a, b)
    assert list(alone[0].state).count("non-periodic") == 1
    assert np.concatenate([a.K_dyn for a in alone]).std() > 0.05 * np.concatenate([a.K_dyn for a in alone]).mean()


def test_stack_refuses_other_structures():
    from hem_cli.core.sweep import sweep_stacked
    from hem_cli.synthetic.family import family

    with pytest.raises(ValueError, match="structure"):
        sweep_stacked([(family(2, "stop")[0], [10.0], [1e-3]), (family(2, "spring")[0], [10.0], [1e-3])])


def write_study(folder):
    shutil.copy(MOUNT, folder / "mount.yaml")
    path = folder / "study.yaml"
    path.write_text("""study: hem.study/1
base: mount.yaml
sweeps:
  - {freq: "1:50", points: 6, amplitude: 1mm}
  - {freq: "20:200", points: 6, amplitude: 0.1mm}
  - {freq: "20:200", points: 6, amplitude: 0.1mm, linear: true}
responses: {kd_at: [100Hz]}
variables:
  rubber.Kr: "330:490 N/mm"
  chamber.C1: "1.3e5:1.9e5 mm^5/N"
  decoupler.gap: "0.5:1.2 mm"
design: {method: lhs, n: 3, seed: 3}
""")
    return path


def test_batch_rows_equal_variant_rows(tmp_path):
    """run_batch of three variants and one that cannot run (Kr < 0: its own failed row) against
    run_variant of each: the same responses (1e-6 relative), point counts, curves and status."""
    from hem_cli.study.designs import sample
    from hem_cli.study.file import load_study
    from hem_cli.study.responses import response_names
    from hem_cli.study.variant import run_batch, run_variant

    study = load_study(str(write_study(tmp_path)))
    values = [list(map(float, v)) for v in sample(study).values]
    bad = [-1.0] + values[0][1:]
    batch = list(enumerate(values[:2] + [bad] + values[2:]))
    rows = run_batch(study, batch)
    alone = [run_variant(study, i, v) for i, v in batch]
    assert [r["status"] for r in rows] == [r["status"] for r in alone]
    assert rows[2]["status"] == "failed" and rows[2]["error"] == alone[2]["error"] != ""
    assert sum(r["status"] == "ok" for r in rows) == 3
    for r, q in zip(rows, alone):
        assert set(r) == set(q)
        for k in r:
            if k in response_names(study):
                np.testing.assert_allclose(r[k], q[k], rtol=1e-6, equal_nan=True, err_msg=k)
            elif k != "time":
                assert r[k] == q[k], k
        assert r["time"] > 0
    gaps = {r["decoupler.gap"] for r in rows}
    assert len(gaps) == 3  # the variants differ where the stacked solve must keep them apart


def test_stacked_wall_chain_sweeps_equal_one_by_one():
    """Stop-law family mounts with wall chains of two branches (the third's k = 0): stacked, the
    same sweeps as alone; the chain moves Kd (so the stacked solve must carry each set's)."""
    from hem_cli.core.sweep import sweep, sweep_stacked
    from hem_cli.core.wall import WallChain
    from hem_cli.synthetic.family import family

    mounts = family(20, "stop")
    f = np.geomspace(4, 40, 4)
    items = [(dataclasses.replace(mounts[k], wall=WallChain(k=(s / mounts[k].C1, 0.5 * s / mounts[k].C1),
                                                             tau=(1e-2, 1e-3))), f, [1e-3, 2e-4])
             for k, s in ((13, 0.3), (7, 0.6), (12, 0.0))]
    alone = [sweep(*it) for it in items]
    for a, b in zip(alone, sweep_stacked(items)):
        same_sweep(a, b)
    bare = sweep(dataclasses.replace(items[1][0], wall=None), f, [1e-3, 2e-4])
    assert np.max(np.abs(bare.K_dyn / alone[1].K_dyn - 1)) > 1e-3


def test_a_batch_of_wall_chain_variants_is_solved_as_one(tmp_path, monkeypatch):
    """A study whose base set has a wall chain (chamber.C1_chain): its batch's nonlinear sweeps go
    to one stacked solve, and the rows equal those of the variants one at a time."""
    import hem_cli.core.sweep as core_sweep
    from hem_cli.study.designs import sample
    from hem_cli.study.file import load_study
    from hem_cli.study.variant import run_batch, run_variant

    path = write_study(tmp_path)
    mount = tmp_path / "mount.yaml"
    text = mount.read_text()
    ap = next(line for line in text.splitlines() if line.startswith("  Ap: "))
    C1 = 1.6014711938264414e-10
    chain = f"  C1_chain:\n    k: {{value: [{0.3 / C1!r}, {0.2 / C1!r}], unit: N/m^5}}\n    tau: {{value: [0.01, 0.001], unit: s}}\n"
    mount.write_text(text.replace(ap + "\n", ap + "\n" + chain))
    study = load_study(str(path))
    assert study.base.has("chamber.C1_chain.k")
    batch = list(enumerate(list(map(float, v)) for v in sample(study).values[:2]))
    calls = []
    stacked = core_sweep.sweep_stacked
    monkeypatch.setattr(core_sweep, "sweep_stacked", lambda items, **kw: calls.append(len(items)) or stacked(items, **kw))
    rows = run_batch(study, batch)
    assert calls == [4]  # two variants x two nonlinear sweeps, as one
    for r, q in zip(rows, [run_variant(study, i, v) for i, v in batch]):
        assert r["status"] == q["status"] == "ok"
        same = [json.dumps({k: v for k, v in x.items() if k != "time"}, sort_keys=True) for x in (r, q)]
        assert same[0] == same[1]  # every number equal (nan where either's is)


def test_the_base_design_runs_with_the_variants_not_after_them(tmp_path):
    """run_study hands the base design to its executor with the sampled variants (one call of
    `run`, the base last), so that no worker waits while it runs alone; its row is the same as
    the base set's variant one at a time."""
    from hem_cli.study.executors import SerialExecutor
    from hem_cli.study.file import load_study
    from hem_cli.study.runner import base_values, run_study
    from hem_cli.study.variant import run_variant

    class Counting(SerialExecutor):
        calls: list = []

        def run(self, study, batches):
            batches = list(batches)
            self.calls.append([i for b in batches for i, _ in b])
            yield from super().run(study, batches)

    path = write_study(tmp_path)
    path.write_text(path.read_text().replace("points: 6", "points: 3").replace("n: 3,", "n: 2,"))
    study = load_study(str(path))
    ex = Counting()
    result = run_study(study, tmp_path / "out", ex)
    assert ex.calls == [[0, 1, -1]] and result.ran == 3
    alone = run_variant(study, -1, base_values(study))
    same = [json.dumps({k: v for k, v in r.items() if k not in ("time", "digest")}, sort_keys=True)
            for r in (result.base, alone)]
    assert same[0] == same[1]
