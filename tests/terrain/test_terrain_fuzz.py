"""Any document at all gives a TerrainSpec / Body or a one-line ConfigError, never another exception."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from footfall.errors import ConfigError
from footfall.io.body import body_from_mapping
from footfall.io.yamlfile import loads_yaml
from footfall.terrain.spec import TerrainSpec, terrain_from_mapping

KEYS = st.sampled_from(["name", "description", "profile", "pieces", "polyline", "start_z_m", "path",
                        "waypoints", "start_s_m", "goal_s_m", "flat", "stairs", "slope", "riser", "box",
                        "gap", "count", "rise_m", "run_m", "angle_deg", "height_m", "depth_m", "x"])
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.text(max_size=4),
                    st.floats(allow_nan=True, allow_infinity=True, width=32), st.sampled_from([0.3, 1.5, -0.2, 1e300]))
DOCS = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                     st.dictionaries(KEYS, inner, max_size=5)), max_leaves=25)
NEAR_VALID = st.fixed_dictionaries(
    {"name": st.sampled_from(["ok", "Bad name", 3]),
     "profile": st.one_of(
         st.fixed_dictionaries({"pieces": st.lists(st.dictionaries(KEYS, DOCS, min_size=1, max_size=1), max_size=5)}),
         st.fixed_dictionaries({"polyline": st.lists(st.lists(SCALARS, min_size=2, max_size=2), max_size=6)}))},
    optional={"path": st.fixed_dictionaries({"waypoints": st.lists(st.lists(SCALARS, min_size=2, max_size=2),
                                                                    max_size=4)}),
              "start_s_m": SCALARS, "goal_s_m": SCALARS})


def _one_line_or_spec(doc) -> None:
    try:
        out = terrain_from_mapping(doc, name_hint="fuzz")
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz")
    else:
        assert isinstance(out, TerrainSpec)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(DOCS)
def test_random_documents(doc):
    _one_line_or_spec(doc)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(NEAR_VALID)
def test_near_valid_specs(doc):
    _one_line_or_spec(doc)


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.sampled_from(["height_m", "thigh_m", "knee_max_deg", "knee_max_rad", "name", "x"]),
                       SCALARS, max_size=4))
def test_random_body_documents(doc):
    try:
        body_from_mapping(doc, name_hint="fuzz")
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz")


@settings(max_examples=100, deadline=None)
@given(st.text(alphabet="name:profilecs-[]{},0123456789. \n\t#&*!|>'\"", max_size=80))
def test_random_yaml_text(text):
    try:
        doc = loads_yaml(text, name="fuzz.yaml")
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    try:
        terrain_from_mapping(doc, name_hint="fuzz.yaml")
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("fuzz.yaml")
