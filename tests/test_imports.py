"""The wrench-space core imports light: no robot, solver, simulator or plotting library until a feature needs it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import egws

#: Libraries that ``import egws`` and the wrench-space core must not load.
HEAVY = ("pinocchio", "coal", "cvxpy", "mujoco", "ray", "viser", "pyarrow", "matplotlib", "threadpoolctl")


def loaded_after(code: str) -> list[str]:
    """Run ``code`` in a fresh interpreter and return which of :data:`HEAVY` are in ``sys.modules`` after it."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "code",
    [
        "import egws",
        "import egws.quality",
        "from egws import grasp_quality, Contact, load_object, QualityResult, ForceLimits",
        "import egws.backends, egws.closure, egws.limits, egws.bounds, egws.gravity, egws.validation",
        "import egws; egws.__version__; dir(egws)",
    ],
)
def test_core_imports_no_heavy_library(code: str) -> None:
    assert loaded_after(code) == []


def test_hull_quality_runs_without_solver_or_robot_libraries() -> None:
    """A whole hull-method evaluation on a box stays free of cvxpy and Pinocchio (threadpoolctl is what it uses to
    keep BLAS on one thread)."""
    code = (
        "import numpy as np, trimesh, egws\n"
        "axes = np.vstack([np.eye(3), -np.eye(3)])\n"
        "contacts = [egws.Contact(0.05 * e, -e, 0.5, 1.0) for e in axes]\n"
        "r = egws.grasp_quality(trimesh.creation.box(extents=[0.1] * 3), contacts, reference=np.zeros(3))\n"
        "assert r.force_closure and r.q > 0"
    )
    assert loaded_after(code) == ["threadpoolctl"]


def test_lazy_names_resolve_to_their_modules() -> None:
    import egws
    import egws.analyzer
    import egws.backends
    import egws.quality

    assert egws.grasp_quality is egws.quality.grasp_quality
    assert egws.GraspAnalyzer is egws.analyzer.GraspAnalyzer
    assert set(egws.__all__) <= set(dir(egws))
    for name in egws.__all__:
        assert getattr(egws, name) is not None
    assert callable(egws.backends.scales_conic) and callable(egws.backends.conic_force_closure)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        egws.nope  # noqa: B018


def test_version_is_single_sourced() -> None:
    import tomllib
    from pathlib import Path

    import egws
    from egws._version import __version__

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "egws._version.__version__"}
    assert egws.__version__ == __version__


def test_submodules_are_reachable_as_attributes_of_the_package() -> None:
    """``egws.objects.object_path`` works after a bare ``import egws`` (the brief's public names)."""
    out = subprocess.run(
        [sys.executable, "-c", "import egws; print(egws.objects.object_path('box').name)"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == "box.obj"
    with pytest.raises(AttributeError, match="no attribute 'no_such_thing'"):
        egws.no_such_thing  # noqa: B018


def test_command_help_loads_no_mesh_library_and_no_hand() -> None:
    """``egws COMMAND --help`` for every command (the object names, the hands and their preshapes listed) imports
    neither trimesh nor scipy, and parses no URDF: start-up stays near the interpreter's."""
    code = (
        "import contextlib, io, json, sys\n"
        "from egws.cli import COMMANDS, main\n"
        "import egws.hand.model as model\n"
        "loads = []\n"
        "original = model.Hand.from_urdf.__func__\n"
        "model.Hand.from_urdf = classmethod(lambda cls, *a, **k: loads.append(a) or original(cls, *a, **k))\n"
        "for name in COMMANDS:\n"
        "    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "        main([name, '--help'])\n"
        "print(json.dumps([len(loads), [m for m in ('trimesh', 'scipy') if m in sys.modules]]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == [0, []]


def modules_after(code: str, names: tuple[str, ...]) -> list[str]:
    """Which of ``names`` are in ``sys.modules`` after ``code`` runs in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps([m for m in {names!r} if m in sys.modules]))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_planning_package_imports_its_modules_on_first_use() -> None:
    """``import egws.planning`` loads no engine, table or dataset module (nor multiprocessing); a name asked for
    loads its module (and no other), and a submodule is reachable as an attribute."""
    engines = ("egws.planning.engines", "egws.planning.table", "egws.planning.dataset", "multiprocessing")
    assert modules_after("import egws.planning", engines) == []
    code = (
        "import egws.planning as planning\n"
        "assert planning.GraspTable.__module__ == 'egws.planning.table'\n"
        "assert planning.engines.LocalEngine is planning.LocalEngine\n"
        "assert set(planning.__all__) <= set(dir(planning))"
    )
    assert modules_after(code, engines) == ["egws.planning.engines", "egws.planning.table", "multiprocessing"]


def test_plan_help_loads_no_engine_and_no_package_metadata() -> None:
    """``egws plan --help`` reads the samplers' names without the engines (multiprocessing) and lists the hands
    without reading installed distributions' metadata (importlib.metadata, which loads the email package)."""
    code = (
        "import contextlib, io\n"
        "from egws.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    main(['plan', '--help'])"
    )
    assert modules_after(code, ("multiprocessing", "concurrent.futures", "importlib.metadata", "email")) == []
