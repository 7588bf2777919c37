"""The `l3` command line: setting overrides."""

from __future__ import annotations

from argparse import Namespace

import pytest

from l3_bringup.cli import _overrides
from l3_bringup.experiment import load_experiment


def test_set_overrides_any_dotted_setting_with_a_yaml_value():
    over = _overrides(Namespace(set=["mapping.parallel=1", "target.schedule.xi_decay=0.9999", "source.case_trial=0"]))
    assert over == {
        "mapping": {"parallel": 1},
        "target": {"schedule": {"xi_decay": 0.9999}},
        "source": {"case_trial": 0},
    }
    settings = load_experiment("mountain_car", over)
    assert settings["mapping"]["parallel"] == 1 and settings["mapping"]["iterations"] == 500_000
    assert settings["target"]["schedule"]["xi_decay"] == 0.9999 and settings["target"]["schedule"]["eta"] == 1.0


@pytest.mark.parametrize("bad", ["mapping.parallel", "=1"])
def test_set_without_a_key_and_value_is_refused(bad):
    with pytest.raises(SystemExit, match="KEY=VALUE"):
        _overrides(Namespace(set=[bad]))
