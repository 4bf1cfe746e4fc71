"""The parameter table (core.parameters) is what the loader, the checks, the model's validation
and calibration enforce: each signed parameter of the example mount, made negative, is refused by
each of them with its own message."""

from __future__ import annotations

import dataclasses

import pytest

from conftest import ROOT
from hem_cli.core.calibrate import FREE_KEYS
from hem_cli.core.lp_model import Decoupler, LPParams, validate_params
from hem_cli.core.parameters import PARAMETERS, by_key
from hem_cli.errors import InputError
from hem_cli.params import QUANTITY_KEYS, entry, load_params, lp_params, merge
from hem_cli.sanity import physical_findings

EXAMPLE = ROOT / "configs/shangguan2006.yaml"
MODEL = [p for p in PARAMETERS if p.name is not None]


def test_every_model_parameter_is_a_field_and_a_free_name():
    fields = {f.name for f in dataclasses.fields(LPParams)} | {f.name for f in dataclasses.fields(Decoupler)}
    assert {p.name for p in MODEL} <= fields
    assert FREE_KEYS == {p.name: p.key for p in MODEL}
    assert list(QUANTITY_KEYS) == [p.key for p in PARAMETERS]


@pytest.mark.parametrize("key", [p.key for p in MODEL if p.sign])
def test_a_value_of_the_wrong_sign_is_refused_everywhere(key):
    p = by_key[key]
    pset = load_params(EXAMPLE)
    params = lp_params(pset)
    assert params.decoupler is not None  # the example has every parameter but the loss factor (set here)
    bad = -1.0 if p.sign == "non-negative" else 0.0
    if p.in_decoupler:
        changed = dataclasses.replace(params, decoupler=dataclasses.replace(params.decoupler, **{p.name: bad}))
        named = key
    else:
        changed = dataclasses.replace(params, **{p.name: bad})
        named = p.name
    with pytest.raises(InputError, match=rf"^{named} = .* must {'be positive' if p.sign == 'positive' else 'not be negative'}"):
        validate_params(changed)
    findings = physical_findings(merge(pset, {key: entry(bad, key)}))
    assert any(f.level == "error" and f.key == key for f in findings), findings
