"""Reading YAML input: a key given twice in one mapping (block or flow, on one line or
two), merge keys, and large or amplifying files refused at once (:mod:`.yaml_safe`).

Each case runs with libyaml's parser and with PyYAML's own (the fallback), both under
the same Python checks.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from helpers import PROBLEMS, PROTO, cli, one_line_error, write_file

from capaman_nlp import load_problem
from capaman_nlp.exceptions import ProblemError
from capaman_nlp.problem import yaml_safe
from capaman_nlp.problem.yaml_safe import MAX_ALIASES, MAX_BYTES, MAX_VALUES, read_yaml
from capaman_nlp.studies.study import MAX_POINTS

PROTO_TEXT = (PROBLEMS / "capaman_prototype.yaml").read_text()
LOADERS = ["python"] + (["libyaml"] if yaml_safe.HAVE_LIBYAML else [])


@pytest.fixture(params=LOADERS, autouse=True)
def loader(request, monkeypatch):
    monkeypatch.setattr(
        yaml_safe,
        "_Loader",
        yaml_safe._CLoader if request.param == "libyaml" else yaml_safe._PyLoader,
    )
    return request.param


def yaml_file(tmp_path: Path, text: str, name: str = "p.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _refusal(path: Path, key: str) -> ProblemError:
    with pytest.raises(ProblemError) as exc:
        load_problem(path)
    assert exc.value.key == key and exc.value.value == str(path)
    return exc.value


def _line_of(text: str, needle: str) -> tuple[int, int]:
    """(line, column), 1-based, of the first ``needle`` in ``text``."""
    i = text.index(needle)
    return text.count("\n", 0, i) + 1, i - text.rfind("\n", 0, i)


# ------------------------------------------------------------------ duplicate keys
@pytest.mark.parametrize(
    "old, new, key, first, second",
    [
        (
            "  torque: [-5.0, 5.0]",
            "  torque: {torque: [-0.6, 0.6], torque: [-100, 100]}",
            "limits.torque.torque",
            "torque: [-0.6",
            "torque: [-100",
        ),
        (
            "masses: {platform: 2.912,",
            "masses: {platform: 2.9, platform: 29,",
            "masses.platform",
            "platform: 2.9,",
            "platform: 29",
        ),
        (
            "  time: [0.1, 0.5]",
            "  time: [0.1, 0.5]\n  torque: [-0.6, 0.6]",
            "limits.torque",
            "torque: [-0.6",
            "torque: [-5.0",
        ),
        (
            "gravity: 9.81",
            "gravity: 9.81\ngravity: 1.62",
            "gravity",
            "gravity: 9.81",
            "gravity: 1.62",
        ),
        (
            "  start_deg: [70.0, 60.0, 85.0]",
            "  start_deg: [70.0, 60.0, 85.0]\n  'start_deg': [0, 0, 0]",
            "trajectory.start_deg",
            "start_deg: [70",
            "'start_deg'",
        ),
    ],
)
def test_a_key_given_twice_is_refused_with_both_places(tmp_path, old, new, key, first, second):
    assert old in PROTO_TEXT
    text = PROTO_TEXT.replace(old, new, 1)
    path = yaml_file(tmp_path, text)
    err = _refusal(path, key)
    (l1, c1), (l2, c2) = sorted([_line_of(text, first), _line_of(text, second)])
    assert err.reason == f"is given twice: at line {l1} column {c1} and at line {l2} column {c2}"
    assert str(path) in str(err)


def test_the_issue_s_one_line_duplicates_are_refused(tmp_path):
    """The issue's cases as written: a flow mapping on one line, where the last value won."""
    path = yaml_file(tmp_path, "limits: {torque: [-0.6, 0.6], torque: [-100, 100]}\n")
    with pytest.raises(
        ProblemError,
        match=r"^limits\.torque = .*: is given twice: at line 1 column 10 and at "
        r"line 1 column 31$",
    ):
        read_yaml(path)
    path = yaml_file(tmp_path, "masses: {platform: 2.9, platform: 29}\n")
    with pytest.raises(
        ProblemError,
        match=r"^masses\.platform = .*given twice: at line 1 column 10 and at "
        r"line 1 column 25$",
    ):
        read_yaml(path)


@pytest.mark.parametrize(
    "text, key",
    [
        ("{1: a, 0x1: b}\n", "1"),  # keys compare as the values they read as
        ("{a: 1, 'a': 2}\n", "a"),
        ("- {a: 1}\n- {b: 1, a: 2, b: 3}\n", "1.b"),  # dotted through a list
        ("a: &a {x: 1}\nb: &b {y: 1}\nc: {<<: *a, <<: *b}\n", "c.<<"),
        ("a: &a {x: 1}\nc: {<<: *a, y: 1, y: 2}\n", "c.y"),
    ],
)
def test_other_duplicates(tmp_path, text, key):
    with pytest.raises(ProblemError, match="is given twice") as exc:
        read_yaml(yaml_file(tmp_path, text))
    assert exc.value.key == key


def test_a_key_may_repeat_in_different_mappings(tmp_path):
    assert read_yaml(yaml_file(tmp_path, "a: {x: 1}\nb: {x: 2}\nc: [{x: 3}, {x: 4}]\n")) == {
        "a": {"x": 1},
        "b": {"x": 2},
        "c": [{"x": 3}, {"x": 4}],
    }


# ------------------------------------------------------------------ merge keys
def test_merge_keys_merge_and_an_explicit_key_overrides(tmp_path):
    text = (
        "base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 3\ne: {x: 4, <<: *b}\n"
        "f: {<<: [{x: 5}, {x: 6, z: 7}], y: 8}\ng: &g {<<: *b, z: 9}\nh: {<<: *g, y: 10}\n"
    )
    assert read_yaml(yaml_file(tmp_path, text)) == {
        "base": {"x": 1, "y": 2},
        "d": {"x": 3, "y": 2},
        "e": {"x": 4, "y": 2},
        "f": {"x": 5, "z": 7, "y": 8},
        "g": {"x": 1, "y": 2, "z": 9},
        "h": {"x": 1, "y": 10, "z": 9},
    }


def test_a_problem_may_merge_a_mapping_and_override_its_keys(tmp_path):
    """``<<`` used to meet the duplicate check before PyYAML's merge handling and the file
    was 'not valid YAML'. Keys written in ``limits`` override the merged ones.
    """
    assert "limits:\n  alpha_deg:" in PROTO_TEXT and "  torque: [-5.0, 5.0]" in PROTO_TEXT
    text = PROTO_TEXT.replace(
        "limits:\n", "limits:\n  <<: {torque: [-1.0, 1.0], velocity: 30.0, time: [0.2, 0.4]}\n", 1
    )
    limits = load_problem(yaml_file(tmp_path, text)).limits
    assert limits.torque == ((-5.0, 5.0),) * 3 and limits.time == (0.1, 0.5)
    assert limits.velocity == (30.0,) * 3


# ------------------------------------------------------------------ size and amplification
def test_a_large_flow_list_is_refused_by_its_size(tmp_path):
    path = yaml_file(
        tmp_path, "name: x\ngeometry: [" + ",".join(["1"] * (1 << 19)) + "]\n"
    )  # 1 MiB
    err = _refusal(path, "<file>")
    assert (
        err.reason
        == f"is {path.stat().st_size} bytes; input files are at most {MAX_BYTES} bytes (256 KiB)"
    )
    assert MAX_BYTES == 256 * 1024


def test_a_flow_list_within_the_size_is_refused_by_its_values(tmp_path):
    """A 256 KiB list of 131 000 values: refused after MAX_VALUES of them (it took 11 s
    and 130 MB to parse in full).
    """
    body = "name: x\ngeometry: [" + ",".join(["1"] * ((MAX_BYTES - 40) // 2)) + "]\n"
    path = yaml_file(tmp_path, body)
    assert MAX_BYTES - 100 < path.stat().st_size <= MAX_BYTES
    err = _refusal(path, "<file>")
    assert err.reason.startswith(f"holds more than {MAX_VALUES} YAML values, aliases expanded")


def test_aliases_count_as_the_values_they_stand_for(tmp_path):
    """A 40 KB file whose 30 aliases stand for 10^9 values (a message quoting it walked them
    all).
    """
    items = ["&a [" + ",".join(["1"] * 19000) + "]"] + [
        f"&{k} [*{p}, *{p}, *{p}]" for p, k in zip("abcdefghij", "bcdefghijk")
    ]
    text = re.sub(r"(?m)^name:.*$", "name: [" + ", ".join(items) + "]", PROTO_TEXT)
    err = _refusal(yaml_file(tmp_path, text), "<file>")
    assert "aliases expanded" in err.reason
    assert len(items) - 1 <= MAX_ALIASES


@pytest.mark.parametrize(
    "text",
    [
        "[" * 10000 + "]" * 10000 + "\n",
        "[" * 25 + "]" * 25 + "\n",
        "- " * 1100 + "x\n",
        "".join(" " * i + "a:\n" for i in range(30)),
    ],
    ids=["flow_10000", "flow_25", "block_1100", "block_30"],
)
def test_deep_nesting_is_refused_by_either_parser(tmp_path, text):
    """Deep lists or mappings: libyaml stops at 1000 levels itself (said the same way now)."""
    with pytest.raises(ProblemError, match=r"nests deeper than 24 levels$"):
        read_yaml(yaml_file(tmp_path, text))


def test_a_recursive_alias_is_refused(tmp_path):
    for text in ("a: &a [1, *a]\n", "a: &a {b: {c: *a}}\n"):
        with pytest.raises(ProblemError, match="is an alias inside the node it names"):
            read_yaml(yaml_file(tmp_path, text))


def test_a_study_list_of_max_points_values_still_reads(tmp_path):
    values = [round(0.1 + 1e-5 * k, 12) for k in range(MAX_POINTS)]
    text = (
        "name: s\nproblem: p.yaml\nvary:\n  masses.payload: ["
        + ", ".join(map(repr, values))
        + "]\n"
    )
    path = yaml_file(tmp_path, text, "s.yaml")
    assert path.stat().st_size <= MAX_BYTES
    assert read_yaml(path)["vary"]["masses.payload"] == values


@pytest.mark.skipif(not yaml_safe.HAVE_LIBYAML, reason="PyYAML without libyaml")
@pytest.mark.parametrize("path", sorted(PROBLEMS.rglob("*.yaml")), ids=lambda p: p.name)
def test_the_shipped_files_read_alike_with_both_parsers(path, monkeypatch):
    monkeypatch.setattr(yaml_safe, "_Loader", yaml_safe._CLoader)
    data = read_yaml(path)
    monkeypatch.setattr(yaml_safe, "_Loader", yaml_safe._PyLoader)
    assert read_yaml(path) == data
    assert path.stat().st_size < MAX_BYTES // 50


# ------------------------------------------------------------------ input files
def _bomb() -> str:
    text, prev = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n', "a"
    for k in "bcdefghi":
        text += f"{k}: &{k} [" + ",".join([f"*{prev}"] * 9) + "]\n"
        prev = k
    return text


PROTO_TEXT = Path(PROTO).read_text()
HOSTILE_FILES = {
    "alias_bomb": (_bomb(), "aliases"),
    "deep_nesting": ("[" * 10000 + "]" * 10000 + "\n", "nests deeper"),
    "duplicate_limits": (
        PROTO_TEXT
        + "\nlimits:\n  alpha_deg: [[60, 90], [50, 120], [80, 100]]\n  time: [0.1, 0.5]\n",
        "given twice",
    ),
    "huge_list": (
        "name: x\ngeometry: [" + ",".join(["1"] * 200000) + "]\n",
        "input files are at most",
    ),
    "huge_time": (
        PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 1e308"),
        "trajectory.initial_time",
    ),
    "time_1e4": (
        PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 1e4"),
        "trajectory.initial_time",
    ),
    "t0_outside_limits": (
        PROTO_TEXT.replace("initial_time: 0.3", "initial_time: 0.0001"),
        "trajectory.initial_time",
    ),
    "tiny_b": (
        PROTO_TEXT.replace("b: 0.080", "b: 1e-300").replace("b: 0.08 ", "b: 1e-300 "),
        "geometry.b",
    ),
    "negative_payload": (
        PROTO_TEXT.replace("bar: 0.100}", "bar: 0.100, payload: -1e-9}"),
        "masses.payload",
    ),
    "many_control_points": (
        PROTO_TEXT.replace("control_points: 10 ", "control_points: 100000 "),
        "trajectory.control_points",
    ),
}


@pytest.mark.parametrize("case", sorted(HOSTILE_FILES))
@pytest.mark.parametrize("command", ["inspect", "solve"])
def test_hostile_problem_files_exit_2_quickly_with_one_short_line(tmp_path, case, command):
    text, word = HOSTILE_FILES[case]
    path = write_file(tmp_path, f"{case}.yaml", text)
    t = time.perf_counter()
    args = [command, "--problem", path] + (
        ["--out", str(tmp_path / "o"), "--no-plots"] if command == "solve" else []
    )
    r = cli(*args, timeout=60)
    assert time.perf_counter() - t < 20
    one_line_error(r, word)
    assert not (tmp_path / "o").exists()


def test_dev_zero_is_refused_at_once():
    t = time.perf_counter()
    r = cli("inspect", "--problem", "/dev/zero", timeout=30)
    one_line_error(r, "not a regular file")
    assert time.perf_counter() - t < 10


def test_exponent_numbers_without_a_dot_are_numbers(tmp_path):
    from capaman_nlp import load_problem

    text = PROTO_TEXT.replace("gravity: 9.81", "gravity: 981e-2")
    assert load_problem(write_file(tmp_path, "e.yaml", text)).gravity == pytest.approx(9.81)


def test_error_messages_quote_at_most_200_characters_of_a_value():
    from capaman_nlp.exceptions import ProblemError

    msg = str(ProblemError("k", list(range(10**6)), "bad"))
    assert len(msg) < 300 and "characters" in msg


@pytest.mark.parametrize(
    "args, key",
    [
        (["--rng-seed", "-1"], "rng_seed"),
        (["--ga-generations", "0"], "ga.generations"),
        (["--ga-population", "1"], "ga.population"),
        (["--ga-option", "elitism=on2"], "ga.elitism"),
        (["--ga-option", "arith=x"], "ga.arith"),
        (["--starts", "0", "--start", "multistart"], "starts"),
        (
            [
                f"--ga-option={k}=0"
                for k in (
                    "arith",
                    "heuristic",
                    "simple",
                    "boundary",
                    "multi_non_uniform",
                    "non_uniform",
                    "uniform",
                )
            ],
            "ga.arith",
        ),
    ],
)
def test_bad_solve_options_name_their_key(tmp_path, args, key):
    r = cli("solve", "--problem", PROTO, "--out", str(tmp_path / "o"), *args)
    one_line_error(r, key)
    assert "must be a int" not in r.stderr and not (tmp_path / "o").exists()


def test_elitism_words_are_read_or_refused():
    from capaman_nlp import GASettings

    assert GASettings.from_strings(["elitism=on"]).elitism is True
    assert GASettings.from_strings(["elitism=off"]).elitism is False


def test_a_huge_integer_in_yaml_is_one_clear_error(tmp_path):
    from capaman_nlp.problem import load_problem as load

    path = tmp_path / "big.yaml"
    path.write_text("name: x\ngravity: " + "9" * 5000 + "\n")
    with pytest.raises(ProblemError) as e:
        load(path)
    assert e.value.key == "<file>" and "cannot read" in e.value.reason
