"""The house rules: one package, one source of every default, one decision maker, no import cycles."""

import ast
import dataclasses
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import anytime_learning
from anytime_learning.agents import decision
from anytime_learning.experiments.config.anytime import AnytimeConfig
from anytime_learning.experiments.config.scenario import Scenario, load
from anytime_learning.experiments.config.schema import ConfigError

ROOT = Path(anytime_learning.__file__).parent
PACKAGES = ("world", "agents", "learning", "monitor", "experiments")


def anytime(*args: str) -> subprocess.CompletedProcess:
    exe = os.path.join(os.path.dirname(sys.executable), "anytime")
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=300)


def test_normal_yaml_states_exactly_the_defaults() -> None:
    assert load("normal") == Scenario()


def test_table1_extends_normal_and_holds_the_only_schedule() -> None:
    t, n = load("table1"), load("normal")
    assert t.world == n.world and t.learning == n.learning and t.evaluation == n.evaluation
    assert [(s.first, s.mean) for s in t.anytime.schedule] == [(1, 250.0), (51, 400.0), (251, 450.0), (451, 50.0), (651, 250.0)]
    assert AnytimeConfig().schedule == () and n.anytime is None
    text = (ROOT / "experiments" / "scenarios" / "table1.yaml").read_text()
    assert "extends: normal" in text and "world:" not in text


def test_extends_merges_and_rejects_cycles(tmp_path) -> None:
    f = tmp_path / "a.yaml"
    f.write_text("extends: table1\nname: a\nworld:\n  target: {mean: 400.0}\nmonitor: {alpha: 0.2}\n")
    a = load(f)
    assert a.world.target.mean == 400.0 and a.world.target.sd == 33.3 and a.monitor.alpha == 0.2
    assert a.monitor.window == 50 and len(a.anytime.schedule) == 5
    (tmp_path / "b.yaml").write_text("extends: c.yaml\n")
    (tmp_path / "c.yaml").write_text("extends: b.yaml\n")
    with pytest.raises(ConfigError, match="extends"):
        load(tmp_path / "b.yaml")
    (tmp_path / "d.yaml").write_text("extends: nowhere\n")
    with pytest.raises(ConfigError, match="d.yaml: extends: no scenario 'nowhere'"):
        load(tmp_path / "d.yaml")


def test_an_empty_scenario_file_is_an_error(tmp_path) -> None:
    f = tmp_path / "empty.yaml"
    f.write_text("# nothing\n")
    with pytest.raises(ConfigError, match="empty scenario"):
        load(f)


def test_run_on_a_scenario_without_an_anytime_section_exits_2_in_one_line() -> None:
    r = anytime("run", "normal", "--out", "/nonexistent/never-written")
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "anytime: missing section" in r.stderr and "Traceback" not in r.stderr
    assert not Path("/nonexistent/never-written").exists()


def _sources() -> list[Path]:
    return [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]


def _module(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(("anytime_learning", *parts))


def test_strategies_are_compiled_in_one_place_only() -> None:
    """Only the decision maker compiles strategies (``agents.tables`` defines how) and builds rule policies."""
    for p in _sources():
        if p.name == "decision.py" and p.parent.name == "agents":
            continue
        calls = {ast.unparse(n.func) for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.Call)}
        assert not calls & {"compile_strategies", "RulePolicy"}, p


def test_every_place_that_plays_a_strategy_uses_the_learners_settings(monkeypatch, tmp_path) -> None:
    """Learner, adoption, execution, block scoring, evaluate and diagnose, with non-default settings."""
    from anytime_learning.experiments.loop.anytime import run
    from anytime_learning.experiments.runtime.evaluate import evaluate
    from anytime_learning.experiments.studies.diagnose import run_diagnosis
    from anytime_learning.experiments.studies.learn import learn
    from anytime_learning.experiments.studies.lesion import quick
    from anytime_learning.world.params import ModelParams

    seen: list[decision.DecisionSettings] = []
    real = decision.DecisionMaker.__init__

    def spy(self, strategies, settings=None) -> None:
        seen.append(settings)
        real(self, strategies, settings or decision.DecisionSettings())

    monkeypatch.setattr(decision.DecisionMaker, "__init__", spy)
    sc = quick(load("table1"))
    lc = dataclasses.replace(sc.learning, sd_weight=0.7, strength_conflict=False, bid_bias=3.0, population=6, episodes=4,
                             hypothesis_every=2, hypothesis_episodes=10)  # fmt: skip
    sc = dataclasses.replace(sc, learning=lc, anytime=dataclasses.replace(
        sc.anytime, episodes=12, schedule=sc.anytime.schedule[:1] + (dataclasses.replace(sc.anytime.schedule[1], last=12),),
        block=6, block_eval_episodes=20, adopt_episodes=10, record=False, learning_episodes_per_executed=24))  # fmt: skip
    want = decision.DecisionSettings(0.7, False, 3.0)
    r = run(sc, "anytime", 0)
    assert r["generations"] == 12 and len(r["blocks"]) == 2
    learn(dataclasses.replace(sc, anytime=None), 3, 0, score_episodes=20)
    evaluate([_any_strategy()], sc, "physics", 10, 0)
    run_diagnosis(sc, ModelParams(), episodes=16, bootstrap=0, candidates=("drag",))
    assert len(seen) > 20 and all(s == want for s in seen), {s for s in seen if s != want}


def _any_strategy():
    from anytime_learning.agents.defaults import default_strategies

    return default_strategies()[0]


def _imports(path: Path) -> set[str]:
    """Every intra-package module ``path`` imports, at any depth (function-level imports included)."""
    me = _module(path)
    pkg = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = pkg.split(".")
            base = base[: len(base) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
            names = [target + "." + a.name for a in node.names] if not node.module else [target]
            out.update(n for n in names if n.startswith("anytime_learning"))
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("anytime_learning"):
            out.add(node.module)
    return out


def test_no_import_cycles() -> None:
    mods = {_module(p): p for p in _sources()}
    graph = {m: {t for t in _imports(p) if t in mods and t != m} for m, p in mods.items()}
    # a package's __init__ re-exporting its own modules is not a cycle of design; drop parent->child edges there
    for m in graph:
        if mods[m].name == "__init__.py":
            graph[m] = {t for t in graph[m] if not t.startswith(m + ".")}
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in graph[m]:
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*path[path.index(t) :], t]))
            if t not in state:
                visit(t, [*path, t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert len(graph) > 40


def test_the_worlds_never_import_the_learner_and_the_learner_never_imports_pymunk() -> None:
    for p in _sources():
        deps = _imports(p)
        text = p.read_text()
        if p.parent.name == "world":
            assert not any(".learning" in d or ".experiments" in d or ".monitor" in d for d in deps), p
        if p.parent.name in ("learning", "agents"):
            assert "pymunk" not in text and not any("world.physics" in d for d in deps), p


def test_a_regular_install_puts_only_anytime_learning_on_the_path(tmp_path) -> None:
    import shutil

    src = tmp_path / "src"  # a copy: building writes a build/ folder next to the sources
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", "build", "out", "*.egg-info", "__pycache__", "results"))
    tmp_path = tmp_path / "wheel"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path),
                        str(src)], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    (wheel,) = tmp_path.glob("anytime_learning-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"anytime_learning"}, tops
    for want in ("__init__.py", "world/task.py", "experiments/cli/commands.py", "experiments/scenarios/normal.yaml",
                 "experiments/scenarios/table1.yaml"):  # fmt: skip
        assert f"anytime_learning/{want}" in names, want
    assert not any("/tests/" in n or n.startswith("tests/") for n in names)
    assert sum(n.endswith(".py") for n in names) > 40


# The parameter modules: what reading a scenario needs. Each is loaded in a fresh interpreter.
CONFIG_MODULES = (
    "world.params", "world.residual_terms", "world.effects", "agents.settings", "learning.config", "monitor.config",
    "experiments.config.schema", "experiments.config.anytime", "experiments.config.conditions",
    "experiments.config.scenario",
)  # fmt: skip
HEAVY = ("numba", "pymunk", "sklearn", "scipy", "rerun", "torch", "gymnasium", "matplotlib", "dask", "stable_baselines3")


def test_configuration_modules_import_nothing_heavy() -> None:
    code = (
        "import sys, importlib\n"
        f"importlib.import_module('anytime_learning.' + sys.argv[1])\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    for mod in CONFIG_MODULES:
        r = subprocess.run([sys.executable, "-c", code, mod], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip() == "", f"{mod} loads {r.stdout.strip()}"


def test_a_scenario_loads_without_a_kernel_or_an_engine() -> None:
    code = (
        "import sys\nfrom anytime_learning.experiments.config.scenario import load\n"
        "load('table1'); load('obstacles')\n"
        "print(','.join(m for m in ('numba', 'scipy') if m in sys.modules))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""  # obstacles.yaml probes its rocks in Pymunk; nothing compiles or fits


# Private names of other libraries that the project reads on purpose, each with its reason.
FOREIGN_PRIVATE = {
    "body._body": "pymunk's cffi handle of a cpBody: the compiled sub-steps write into Chipmunk's bodies (world/chipmunk.py)",
    "b._body": "the same handle, for the offsets checked against Pymunk's public API at start-up",
    "self.space._space": "pymunk's cffi handle of the cpSpace that cpSpaceStep is called on",
    "caching.CacheImpl._locator_classes": "numba's hook for a cache locator: the package-wide stamp (world/kernel_cache.py)",
    "os._exit": "the standard library's exit without clean-up, for a worker after a fatal signal",
    "pymunk._chipmunk": "Pymunk's cffi module (ffi, lib): the compiled sub-steps call cpSpaceStep through it",
}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _imported(tree: ast.AST) -> set[str]:
    """The names a module binds by importing: modules and what it took from them."""
    return {a.asname or a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom) for a in n.names}


def _own_names(tree: ast.AST, imported: set[str]) -> set[str]:
    """Every name a module defines: its functions and classes, its variables and arguments, and the attributes it
    sets on its own objects (not on what it imported: patching another module's private name is reading it)."""
    out: set[str] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            out.add(n.name)
        elif isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store):
            out.add(n.id)
        elif isinstance(n, ast.Attribute) and isinstance(n.ctx, ast.Store):
            if not (isinstance(n.value, ast.Name) and n.value.id in imported):
                out.add(n.attr)
        elif isinstance(n, ast.arg):
            out.add(n.arg)
    return out


def _private_reads(p: Path) -> list[str]:
    tree = ast.parse(p.read_text())
    imported = _imported(tree)
    mine = _own_names(tree, imported)
    found = []
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom | ast.Import):
            path = [n.module or ""] if isinstance(n, ast.ImportFrom) else []
            for name in [*path, *(a.name for a in n.names)]:
                if any(_private(part) for part in name.split(".")) and name not in FOREIGN_PRIVATE:
                    found.append(f"{p}:{n.lineno} import of {name}")
        elif isinstance(n, ast.Attribute) and _private(n.attr) and ast.unparse(n) not in FOREIGN_PRIVATE:
            on_import = isinstance(n.value, ast.Name) and n.value.id in imported  # a module's or an imported name's
            if on_import or n.attr not in mine:
                found.append(f"{p}:{n.lineno} {ast.unparse(n)}")
        elif isinstance(n, ast.Call) and ast.unparse(n.func) in ("getattr", "setattr", "hasattr") and len(n.args) > 1:
            obj, name = n.args[0], n.args[1]
            own = isinstance(obj, ast.Name) and obj.id in ("self", "cls") and getattr(name, "value", None) in mine
            if isinstance(name, ast.Constant) and isinstance(name.value, str) and _private(name.value) and not own:
                found.append(f"{p}:{n.lineno} {ast.unparse(n)}")
    return found


def test_no_module_reads_another_modules_private_names() -> None:
    """The package's modules; the reference results' own scripts (``experiments/results/``) are records of how a
    figure was made, some of them by patching an operator, and stay as they ran."""
    code = [p for p in [*_sources(), ROOT / "__init__.py"] if "results" not in p.relative_to(ROOT).parts]
    found = [f for p in code for f in _private_reads(p)]
    assert not found, "\n".join(found)


def test_the_private_name_rule_catches_a_read(tmp_path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("from . import playout as pl\nfrom .x import _y\n_steps = 1\npl._steps\npl._other = 2\npl._other\n")
    assert len(_private_reads(bad)) == 4  # the import, the read despite an own _steps, the patch and its read


MAX_FUNCTION_LINES = 60


def test_no_function_over_60_lines_outside_the_compiled_kernels() -> None:
    """A compiled kernel (``@jit``) keeps its loop whole: splitting it would cost calls in the hot path."""
    long = []
    for p in _sources():
        for n in ast.walk(ast.parse(p.read_text())):
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and n.end_lineno - n.lineno + 1 > MAX_FUNCTION_LINES:
                if not any("jit" in ast.unparse(d) for d in n.decorator_list):
                    long.append(f"{p}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)")
    assert not long, "\n".join(long)
