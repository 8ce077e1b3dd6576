"""The YAML reader on libyaml's parser and on PyYAML's pure-Python one: the same values from every
shipped YAML file, and the same strictness (alias bounds, duplicate keys, non-finite numbers,
nesting) on both."""

from __future__ import annotations

import math

import pytest
import yaml

from edge import config as config_module
from edge.config import parse_yaml
from edge.errors import ConfigError
from edge.paths import CONFIG_DIR

LOADERS = [config_module._StrictLoader]
if getattr(config_module, "_StrictCLoader", None) is not None:
    LOADERS.append(config_module._StrictCLoader)

BILLION_LAUGHS = "".join(
    ['l0: &l0 ["lol"]\n']
    + [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 10)]
    + ["align: {step: *l9}\n"]
)
DEEP_LAUGHS = "".join(  # 90 aliases (under the bound), 3^30 nodes expanded
    ["m0: &m0 [x]\n"] + [f"m{i}: &m{i} [*m{i - 1}, *m{i - 1}, *m{i - 1}]\n" for i in range(1, 31)]
    + ["can: {channel: *m30}\n"]
)


def _same(a, b) -> bool:
    """Equal values of equal types all the way down (1 and 1.0 and True differ), keys in the same order."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def test_libyaml_is_used_where_pyyaml_has_it():
    c_loader = getattr(config_module, "_StrictCLoader", None)
    assert (config_module._LOADER is c_loader) == bool(yaml.__with_libyaml__)


@pytest.mark.skipif(len(LOADERS) < 2, reason="PyYAML built without libyaml")
def test_both_loaders_give_the_same_values_for_every_shipped_file():
    files = sorted(CONFIG_DIR.rglob("*.yaml"))
    assert len(files) > 20
    for path in files:
        text = path.read_text(encoding="utf-8")
        py, c = (yaml.load(text, Loader=L) for L in LOADERS)  # noqa: S506 - SafeLoader parts
        assert _same(py, c), path
    # the things the strict loader adds: YAML 1.2 exponents, merges overridden by an explicit key
    text = "a: 1e-3\nb: -5E+2\nc: &c {x: 1, y: 2}\nd:\n  <<: *c\n  x: 3\ne: [1, 2.5, yes, ~, '7']\n"
    py, c = (yaml.load(text, Loader=L) for L in LOADERS)  # noqa: S506
    assert _same(py, c) and c["a"] == 1e-3 and c["d"] == {"x": 3, "y": 2}


@pytest.mark.parametrize("loader", LOADERS, ids=lambda L: L.__name__)
@pytest.mark.parametrize(
    ("text", "message"),
    [
        (BILLION_LAUGHS, "aliases expand to more than 100000 nodes"),
        ("a: &a x\nb: [" + ", ".join(["*a"] * 101) + "]\n", "more than 100 aliases"),
        (DEEP_LAUGHS, "aliases expand to more than 100000 nodes"),
        ("align:\n  step: 0.005\n  step: 0.01\n", "duplicate key 'step' (first at line 2)"),
        ("align: {step: .nan}\n", "non-finite number"),
        ("[" * 5_000 + "]" * 5_000, "nested too deeply"),
        ("can: [unclosed\n", "invalid YAML at line 2"),
        ("a: !!python/object/apply:os.system [true]\n", "could not determine a constructor"),
    ],
    ids=["billion-laughs", "many-aliases", "few-aliases-deep", "duplicate", "nan", "deep", "unclosed",
         "python-tag"],
)
def test_both_loaders_reject_the_same_documents(monkeypatch, loader, text, message):
    monkeypatch.setattr(config_module, "_LOADER", loader)
    with pytest.raises(ConfigError) as err:
        parse_yaml(text, source="user.yaml")
    assert message in str(err.value) and err.value.file == "user.yaml"
    assert len(str(err.value)) < 400
