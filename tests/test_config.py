"""Config files and ``--set`` overrides (tplfd.config): TOML loading, value parsing, building configs."""

from __future__ import annotations

import dataclasses

import pytest

from tplfd import cli
from tplfd.config import apply_overrides, build, load_toml, to_toml
from tplfd.errors import InputError
from tplfd.learn import GMMConfig, GroupingConfig


@dataclasses.dataclass(frozen=True)
class Shapes:
    """A config with every kind of sequence field that build treats differently."""

    pair: tuple[int, int] = (1, 2)
    maybe_pair: tuple[float, float] | None = None
    names: list[str] = dataclasses.field(default_factory=list)


def write(tmp_path, text):
    path = tmp_path / "cell.toml"
    path.write_text(text)
    return path


def test_load_toml_reads_one_table_per_stage(tmp_path):
    path = write(tmp_path, '[grouping]\neps = 0.06\n[gmm]\nauto_range = [3, 9]\n[vision]\ndetector = "orb"\n')
    assert load_toml(path) == {"grouping": {"eps": 0.06}, "gmm": {"auto_range": [3, 9]},
                               "vision": {"detector": "orb"}}
    assert load_toml(str(path)) == load_toml(path)
    assert load_toml(None) == {}


def test_load_toml_names_a_missing_or_broken_file(tmp_path):
    with pytest.raises(InputError, match="nowhere.toml: config file not found"):
        load_toml(tmp_path / "nowhere.toml")
    broken = write(tmp_path, "[grouping\neps = 0.06\n")
    with pytest.raises(InputError, match="cell.toml: not valid TOML"):
        load_toml(broken)


@pytest.mark.parametrize("raw, value", [
    ("3", 3), ("0.1", 0.1), ("-2e-3", -2e-3), ("true", True), ('"sift"', "sift"), ("[2, 8]", [2, 8]),
    ("sift", "sift"),                        # not a TOML value: kept as the plain string
    ("a=b", "a=b"),                          # everything after the first '=' is the value
    ("  7  ", 7),                            # white space around the value is dropped
])
def test_set_values_are_parsed_as_toml_values(raw, value):
    assert apply_overrides({}, [f"stage.field={raw}"]) == {"stage": {"field": value}}


def test_overrides_apply_in_order_over_the_file_and_leave_it_unchanged():
    tables = {"grouping": {"eps": 0.05, "maxlead": 25}}
    merged = apply_overrides(tables, ["grouping.eps=0.07", " grouping.eps = 0.08", "relevance.n_relevant=3"])
    assert merged == {"grouping": {"eps": 0.08, "maxlead": 25}, "relevance": {"n_relevant": 3}}
    assert tables == {"grouping": {"eps": 0.05, "maxlead": 25}}
    assert apply_overrides(tables, []) == tables


def test_a_dotted_field_keeps_its_dots_after_the_stage():
    assert apply_overrides({}, ["teach.gmm.reg=0.1"]) == {"teach": {"gmm.reg": 0.1}}


@pytest.mark.parametrize("assignment", ["grouping.eps", "eps=0.05", "=3", ""])
def test_a_malformed_assignment_is_named(assignment):
    with pytest.raises(InputError, match=f"--set {assignment!r}: expected stage.field=value"):
        apply_overrides({}, [assignment])


def test_build_replaces_the_given_fields_and_keeps_the_others():
    base = GroupingConfig(maxlead=10)
    built = build(base, {"eps": 0.07}, "grouping")
    assert built == GroupingConfig(eps=0.07, maxlead=10)
    assert base == GroupingConfig(maxlead=10)
    assert build(base, None, "grouping") == base and build(base, {}, "grouping") == base


def test_build_names_unknown_fields_and_the_known_ones():
    with pytest.raises(InputError, match=r"\[grouping\] has unknown field\(s\) \['epsilon', 'lead'\]; "
                                         r"known: \['angle_floor', 'eps', 'maxlead', 'step'\]"):
        build(GroupingConfig(), {"epsilon": 0.1, "lead": 3, "eps": 0.1}, "grouping")


def test_build_turns_toml_arrays_into_tuples_only_for_tuple_fields():
    built = build(Shapes(), {"pair": [3, 4], "maybe_pair": [0.5, 1.5], "names": ["a", "b"]}, "shapes")
    assert built.pair == (3, 4) and built.maybe_pair == (0.5, 1.5) and built.names == ["a", "b"]
    gmm = build(GMMConfig(), apply_overrides({}, ["gmm.auto_range=[3, 9]"])["gmm"], "gmm")
    assert gmm.auto_range == (3, 9) and gmm == GMMConfig(auto_range=(3, 9))


def test_build_passes_on_the_configs_own_validation():
    with pytest.raises(InputError, match="auto_range"):
        build(GMMConfig(), {"auto_range": [9, 3]}, "gmm")
    with pytest.raises(InputError, match="eps must be > 0"):
        build(GroupingConfig(), {"eps": -0.1}, "grouping")


def test_build_names_the_table_of_a_value_of_the_wrong_type():
    with pytest.raises(InputError, match=r"\[grouping\]: .*str"):
        build(GroupingConfig(), {"eps": "small"}, "grouping")


def test_tplfd_config_prints_a_file_that_teach_reads_back_to_the_same_config(tmp_path, capsys):
    from tplfd.teach_config import TeachConfig

    assert cli.main(["config", "--set", "gmm.fusion=gaussian", "--set", "relevance.seed=3"]) == 0
    path = write(tmp_path, capsys.readouterr().out)
    text = path.read_text()
    assert "[gmm]" in text and 'fusion = "gaussian"' in text and "# iter_tot = (none)" in text
    wanted = dataclasses.replace(TeachConfig(), gmm=dataclasses.replace(TeachConfig().gmm, fusion="gaussian"),
                                 relevance=dataclasses.replace(TeachConfig().relevance, seed=3))
    assert TeachConfig.from_tables(load_toml(path)) == wanted


def test_to_toml_refuses_a_value_toml_cannot_hold():
    assert to_toml({"a": {"x": [1, 2.5], "on": False, "name": 'say "hi"'}}) == '[a]\nx = [1, 2.5]\non = false\nname = "say \\"hi\\""\n'
    with pytest.raises(InputError, match="x: a dict has no TOML form"):
        to_toml({"a": {"x": {"nested": 1}}})
