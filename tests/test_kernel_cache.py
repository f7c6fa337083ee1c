"""Numba's disk cache is keyed on all the kernel sources (world.kernel_cache), and a study compiles once."""

import shutil
import subprocess
import sys
import textwrap

import numba
import pytest

from anytime_learning.agents import playout
from anytime_learning.world import kernel_cache
from anytime_learning.world import task as T


def test_the_package_kernels_use_the_package_stamp() -> None:
    for kernel in (playout._steps, T.read_sensors):
        loc = kernel._cache._impl.locator
        assert isinstance(loc, kernel_cache._PackageStamp), type(loc)
        assert loc.get_source_stamp() == kernel_cache.source_stamp()

    @numba.njit(cache=True)
    def elsewhere(x):  # a function outside the package keeps numba's own stamp (its own file)
        return x + 1

    assert not isinstance(elsewhere._cache._impl.locator, kernel_cache._PackageStamp)


def test_an_edit_to_any_kernel_file_changes_every_kernels_stamp(tmp_path, monkeypatch) -> None:
    for folder in kernel_cache.FOLDERS:
        shutil.copytree(kernel_cache.ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(kernel_cache, "ROOT", tmp_path)
    kernel_cache.source_stamp.cache_clear()
    try:
        before = kernel_cache.source_stamp()
        (tmp_path / "world" / "task.py").write_text((tmp_path / "world" / "task.py").read_text() + "\n# an edit\n")
        kernel_cache.source_stamp.cache_clear()
        assert kernel_cache.source_stamp() != before
    finally:
        kernel_cache.source_stamp.cache_clear()


@pytest.mark.slow
def test_a_stale_inlined_function_is_not_loaded_from_the_cache(tmp_path) -> None:
    """Two processes on a copy of the package: an edit to ``task.wrap`` (inlined by the model's kernels) must
    change what the model's step computes in the second, though ``model.py`` itself did not change."""
    src = kernel_cache.ROOT
    pkg = tmp_path / "anytime_learning"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for folder in kernel_cache.FOLDERS:
        shutil.copytree(src / folder, pkg / folder, ignore=shutil.ignore_patterns("__pycache__"))
    probe = textwrap.dedent("""
        import numpy as np
        from anytime_learning.world.effects import Extensions, SpeedLag
        from anytime_learning.world.model import KinematicModel, ModelParams, step_one
        m = KinematicModel(ModelParams(Extensions(speed_lag=SpeedLag(1.0, 0.5)))).tables[0, 0]
        print(step_one(0.0, 0.0, 3.0, 0.0, 1.0, 0.0, 0.0, 1.0, 3.1, 100.0, m, np.empty(28))[2])
    """)
    env = {"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"}
    first = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True).stdout
    task = pkg / "world" / "task.py"
    task.write_text(task.read_text().replace("def wrap(a: float) -> float:", "def wrap(a: float) -> float:\n    return 0.5\n", 1))
    second = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True).stdout
    assert first != second, (first, second)


@pytest.mark.slow
@pytest.mark.parametrize("threads", [1, 2])
def test_after_the_compile_step_the_workers_compile_nothing(tmp_path, threads: int) -> None:
    """A fresh cache, filled by the compile step alone: then a study of every condition (each effect's physics,
    the model monitor's fits) saves nothing new, in its workers or anywhere (numba says what it saves with
    NUMBA_DEBUG_CACHE)."""
    import os

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_DEBUG_CACHE": "1"}
    warm = ("from anytime_learning.experiments.config.scenario import load\n"
            "from anytime_learning.experiments.studies.lesion import quick\n"
            "from anytime_learning.experiments.studies.warm import compile_kernels\n"
            f"compile_kernels(quick(load('effects')), threads={threads})")  # fmt: skip
    first = subprocess.run([sys.executable, "-c", warm], env=env, capture_output=True, text=True, check=True)
    assert "compiling the kernels" in first.stderr and "data saved" in first.stdout
    study = [sys.executable, "-m", "anytime_learning.experiments.cli", "run", "effects", "--quick", "--no-record",
             "--seeds", "1", "--threads", str(threads), "--out", str(tmp_path / "out")]  # fmt: skip
    second = subprocess.run(study, env=env, capture_output=True, text=True, check=True)
    assert "data saved" not in second.stdout, [ln for ln in second.stdout.splitlines() if "data saved" in ln][:5]


def test_a_failed_compile_step_is_one_line_and_the_study_goes_on(capsys) -> None:
    import dataclasses

    from anytime_learning.experiments.config.scenario import load
    from anytime_learning.experiments.studies.warm import compile_before_workers

    broken = dataclasses.replace(load("table1"), name=lambda: None)  # cannot be sent to the compile process
    s = compile_before_workers(broken)
    err = capsys.readouterr().err
    assert isinstance(s, float) and "compiling the kernels ahead failed" in err and "the runs compile them" in err
