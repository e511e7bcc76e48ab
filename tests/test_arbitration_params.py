"""The arbitration's parameters are described once: the defaults equal the shipped YAML, and every
field carries its range and description (the node declares its parameters from them)."""
from dataclasses import fields

import pytest

from gaze_intent_core.arbitration.params import RANGES, ArbitrationParams, check_field, param_doc, param_kind
from gaze_intent_experiments.datagen.loop import node_params


def test_defaults_equal_the_shipped_yaml_and_it_names_every_field():
    shipped = {k: v for k, v in node_params("arbitration").items() if k not in ("mode", "use_sim_time")}
    names = {f.name for f in fields(ArbitrationParams)}
    assert set(shipped) == names
    d = ArbitrationParams()
    for name, value in shipped.items():
        want = tuple(float(x) for x in value) if isinstance(value, list) else float(value)
        assert getattr(d, name) == want, name
    assert ArbitrationParams.from_dict(shipped) == d


def test_every_field_has_a_range_and_a_description_and_the_range_is_checked():
    for f in fields(ArbitrationParams):
        assert param_kind(f.name) in set(RANGES) | {"box"} and len(param_doc(f.name)) > 10
    assert check_field("alpha_max", 1.0) == "alpha_max must be in [0, 1), got 1.0"
    assert check_field("workspace_min", [0.0, 1.0]).startswith("workspace_min must be 3 finite numbers")
    assert check_field("disagree_cos", -0.5) is None


@pytest.mark.parametrize("name", ["pick_retreat_m", "pick_nearest_m"])
def test_the_deleted_variants_are_refused_as_unknown(name):
    with pytest.raises(ValueError, match="unknown parameter.*" + name):
        ArbitrationParams.from_dict({name: 0.0})
