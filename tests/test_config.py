"""Config loading: the default loads; bad files fail naming the file and the key path."""

from __future__ import annotations

import pytest

from edge.config import load_config
from edge.errors import ConfigError
from edge.paths import DEFAULT_CONFIG


def test_default_config_loads_with_six_nodes():
    cfg = load_config()
    assert [n.name for n in cfg.nodes] == ["WS1", "WS2", "WS3", "WS4", "BG1", "BG2"]
    assert cfg.align.step == pytest.approx(0.005)
    # Manchester benchmark masses: (32000 + 2*2615 + 4*1813) / 4 = 11 120.5 kg per axle
    assert cfg.vehicle.axle_load == pytest.approx(11120.5 * 9.81)
    assert cfg.bogie_of(1) == 1 and cfg.bogie_of(2) == 1 and cfg.bogie_of(3) == 2


@pytest.mark.parametrize(
    ("override", "key", "text"),
    [
        ("estimator.tuning.bogus=1", "estimator.tuning.bogus", "unknown key"),
        ("align.step=-0.1", "align.step", "must be > 0"),
        ("can.bitrate=fast", "can.bitrate", "expected an integer"),
        ("assessment.method=magic", "assessment.method", "must be one of"),
        ("assessment.classes.low=0.01", "assessment.classes", "very_low < low"),
    ],
)
def test_bad_values_name_file_and_key(override, key, text):
    with pytest.raises(ConfigError) as err:
        load_config(None, [override])
    assert err.value.key == key
    assert err.value.file == str(DEFAULT_CONFIG)
    assert text in str(err.value)


def test_missing_value_and_missing_file(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text(DEFAULT_CONFIG.read_text().replace("    mass: 1813.0\n", ""))
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    assert err.value.key == "vehicle.wheelset.mass" and "missing" in str(err.value)
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml")


def test_invalid_yaml_reports_line(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("can: [unclosed\n")
    with pytest.raises(ConfigError, match="invalid YAML at line"):
        load_config(bad)
