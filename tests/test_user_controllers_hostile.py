"""A controller from a user's file, as a careless or hostile user writes it.

Every mistake gets one line that names the file and what is wrong (a :class:`ValueError`:
``ControllerError`` or ``ScenarioError``), never a traceback from inside the package nor a
silent wrong answer. These cases fail before anything is compiled, except where said.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import quadswarm as qs
from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import ControllerError, get_controller

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = (ROOT / "examples" / "controllers" / "pd_position.py").read_text()
CALL = 'recorded=[("z_integral", "z_integral", 0)], distributed=True,'
BUILD = "    return params, {}\n"


def _edited(old: str, new: str) -> str:
    assert EXAMPLE.count(old) == 1, old
    return EXAMPLE.replace(old, new)


DECLARATIONS = {  # the file's text -> what the one line says
    "params_one_bare_pair": (_edited("PARAMS = (", "PARAMS = ('kp', float)\n_ = ("),
                             "params: 'kp' is not a (name, kind) pair"),
    "params_a_type": (_edited("PARAMS = (", "PARAMS = float\n_ = ("),
                      "params: fields must be a sequence of (name, kind) pairs"),
    "state_a_dict": (_edited('STATE = (("z_integral", float),)', 'STATE = {"z_integral": float}'),
                     "state: fields must be a sequence of (name, kind) pairs, got dict"),
    "params_name_a_number": (_edited("PARAMS = (", "PARAMS = ((3, float),)\n_ = ("),
                             "params: (3, <class 'float'>) is not a (name, kind) pair"),
    "recorded_a_name": (_edited(CALL, 'recorded=["z_integral"], distributed=True,'),
                        "recorded entry 'z_integral' is not a (label, state field, index)"),
    "recorded_a_pair": (_edited(CALL, 'recorded=[("z", "z_integral")], distributed=True,'),
                        "recorded entry ('z', 'z_integral') is not a (label, state field"),
    "recorded_index_text": (_edited(CALL, 'recorded=[("z", "z_integral", "0")], distributed=1,'),
                            "recorded entry ('z', 'z_integral', '0') is not a (label"),
    "name_a_number": (_edited('name="pd-position"', "name=3"), "controller name 3: a name is"),
    "name_empty": (_edited('name="pd-position"', 'name=""'), "controller name '': a name is"),
    "name_a_reference": (_edited('name="pd-position"', 'name="other.py:PD"'),
                         "controller name 'other.py:PD': a name is"),
    "build_not_a_function": (_edited("build=build,", "build=3,"), "build is not a function"),
    "exits_on_import": ("import sys\n\nsys.exit(3)\n", "cannot load it: SystemExit: 3"),
}


@pytest.mark.parametrize("case", sorted(DECLARATIONS))
def test_a_misdeclared_controller_gets_one_line_naming_its_file(case, tmp_path):
    text, expected = DECLARATIONS[case]
    path = tmp_path / f"{case}.py"
    path.write_text(text)
    with pytest.raises(ControllerError) as info:
        get_controller(f"{path}:PD")
    message = str(info.value)
    assert message.startswith(f"{path}: ") and expected in message, message
    assert "\n" not in message


BUILDS = {  # what build does -> what the one line says
    "raises_zero_division": (_edited(BUILD, "    return params, {'z_integral': 1 / 0}\n"),
                             "build failed: ZeroDivisionError: division by zero"),
    "raises_attribute_error": (_edited(BUILD, "    return params, {}.nope\n"),
                               "build failed: AttributeError: "),
    "raises_key_error": (_edited(BUILD, "    return params, {}['x']\n"),
                         "build failed: KeyError: 'x'"),
    "returns_a_list": (_edited(BUILD, "    return list(params), {}\n"),
                       "params: build must return a dict by field name, got list"),
    "returns_nan": (_edited(BUILD, "    return {**params, 'kd': float('nan')}, {}\n"),
                    "params: field 'kd' is NaN"),
    "int_gets_a_fraction": (
        _edited(BUILD, "    return {**params, 'n': 1.7}, {}\n").replace(
            'PARAMS = (("kp", float),', 'PARAMS = (("n", int), ("kp", float),'),
        "params: field 'n' must be a whole number (int), got 1.7"),
    "bool_gets_a_half": (
        _edited(BUILD, "    return {**params, 'on': 0.5}, {}\n").replace(
            'PARAMS = (("kp", float),', 'PARAMS = (("on", bool), ("kp", float),'),
        "params: field 'on' must be 0 or 1 (bool), got 0.5"),
    "starts_at_nan": (_edited(BUILD, "    return params, {'z_integral': float('nan')}\n"),
                      "state: field 'z_integral' is NaN"),
}


@pytest.mark.parametrize("case", sorted(BUILDS))
def test_a_broken_build_gets_one_line_naming_its_file(case, tmp_path):
    text, expected = BUILDS[case]
    path = tmp_path / f"{case}.py"
    path.write_text(text)
    scenario = load_scenario("paper-s1").with_changes(controller=f"{path}:PD")
    with pytest.raises(ValueError) as info:
        build_setup(scenario)
    message = str(info.value)
    assert f"{path}:PD" in message and expected in message, message
    assert "\n" not in message


@pytest.mark.parametrize("default", ["-1.0", "float('nan')"])
def test_an_options_default_outside_its_own_bounds_is_refused(default, tmp_path):
    path = tmp_path / "bad_default.py"
    path.write_text(_edited('Field(1.0, gt=0, description="position gain',
                            f'Field({default}, gt=0, description="position gain'))
    with pytest.raises(ValueError, match=r"kp: Input should be"):
        build_setup(load_scenario("paper-s1").with_changes(controller=f"{path}:PD"))
    with pytest.raises(ValueError) as info:  # the file named on the command line instead
        build_setup(load_scenario("paper-s1"), f"{path}:PD")
    message = str(info.value)
    assert f"({path}:PD) options: kp: Input should be" in message and "\n" not in message


@pytest.mark.parametrize("folder", ["v1.pyfiles", "v1.py:old", "v1:2"])
def test_a_folder_named_like_a_reference_is_not_cut_at_its_name(folder, tmp_path):
    path = tmp_path / folder / "pd.py"  # ".py" or ":" inside the path, before the file's own
    path.parent.mkdir()
    path.write_text(EXAMPLE)
    for reference in (f"{path}:PD", str(path)):
        assert get_controller(reference).source == f"{path}:PD"


def test_an_exception_raised_by_your_step_names_your_file(monkeypatch):
    # how the loop reports what a compiled step raised (`raise ValueError(...)` in a step)
    from quadswarm import simulator

    def raising_loop(*args):
        raise ValueError("my step failed")

    monkeypatch.setattr(simulator, "_compiled", lambda spec, args, notice=True: raising_loop)
    reference = f"{ROOT / 'examples' / 'controllers' / 'pd_position.py'}:PD"
    with pytest.raises(ControllerError, match=r"pd_position.py:PD: its step raised ValueError: "
                                              r"my step failed$"):
        qs.run("paper-s1", controller=reference, duration_s=0.01)
    with pytest.raises(ValueError, match="^my step failed$"):  # the package's own: a bug
        qs.run("paper-s1", duration_s=0.01)


def test_two_files_with_one_controller_name_are_not_compared_as_one(tmp_path):
    # the comparison flies its controllers by name: the second file's controller would fly
    # twice (or once, the first one dropped) under the name of both
    from quadswarm.study import resolve_controllers

    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "pd.py").write_text(EXAMPLE)
    first, second = f"{tmp_path / 'a' / 'pd.py'}:PD", f"{tmp_path / 'b' / 'pd.py'}:PD"
    with pytest.raises(ValueError, match=r"b/pd.py:PD: its controller is named 'pd-position', "
                                         r"like that of .*a/pd.py:PD; give one of them"):
        resolve_controllers([first, second])
    assert resolve_controllers([first, "pid", first]) == ("pd-position", "pid")


def test_a_distributed_function_that_raises_names_your_file(tmp_path):
    # asked when a batch decides whether its runs may fly side by side
    path = tmp_path / "distributed.py"
    path.write_text(_edited(CALL, CALL.replace("distributed=True", "distributed=lambda o: 1 / 0")))
    spec = get_controller(f"{path}:PD")
    with pytest.raises(ControllerError, match=rf"\({path}:PD\): distributed failed: "
                                              "ZeroDivisionError: division by zero$"):
        spec.is_distributed(spec.validated_options())


def test_the_code_flown_is_the_code_whose_hash_tags_it(tmp_path, monkeypatch):
    # a file saved again between its hash and its import: the tag (and the disk cache under
    # it) would carry the hash of one version and the compiled code of the other
    from quadswarm import controllers

    path = tmp_path / "saved_twice.py"
    path.write_text(EXAMPLE)
    imported = controllers._import_file

    def saved_meanwhile(*args):
        path.write_text(EXAMPLE.replace('Field(1.0, gt=0, description="position gain',
                                        'Field(1.5, gt=0, description="position gain'))
        return imported(*args)

    monkeypatch.setattr(controllers, "_import_file", saved_meanwhile)
    spec = get_controller(f"{path}:PD")
    assert spec.validated_options().kp == 1.0  # the version that was hashed


def test_a_file_with_one_controller_of_its_own_needs_no_name(tmp_path):
    # the package's controllers it imports, and a second name for its own, are not others
    path = tmp_path / "one.py"
    path.write_text("from quadswarm.controllers.pid import CONTROLLER as PID\n" + EXAMPLE
                    + "\nALIAS = PD\n")
    assert get_controller(str(path)).source == f"{path}:PD"
    (tmp_path / "two.py").write_text(EXAMPLE + "\nOTHER = PD.__class__(**{**PD.__dict__, "
                                                "'name': 'other'})\n")
    with pytest.raises(ControllerError, match="defines 2 Controller values; name one"):
        get_controller(str(tmp_path / "two.py"))


def test_a_controller_registered_from_your_module_gets_a_new_tag_after_an_edit(tmp_path,
                                                                                monkeypatch):
    # its loop is cached under its tag, in a cache that sees edits of the package's own files
    # only: under the module and name of its step alone, an edited step would fly old code
    import importlib

    from quadswarm.controllers import REGISTRY, register

    path = tmp_path / "mine_registered.py"
    path.write_text(_edited('name="pd-position"', 'name="mine-registered"'))
    monkeypatch.syspath_prepend(str(tmp_path))
    mine = importlib.import_module("mine_registered")
    try:
        first = register(mine.PD)
        path.write_text(path.read_text().replace("f[2] -= p.ki_z", "f[2] -= 2.0 * p.ki_z"))
        importlib.reload(mine)  # as a notebook does after an edit
        second = register(mine.PD)  # not refused as another controller's name
        assert first.tag != second.tag and REGISTRY["mine-registered"] is second
    finally:
        REGISTRY.pop("mine-registered", None)
        sys.modules.pop("mine_registered", None)
