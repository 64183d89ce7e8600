"""The package's layering (docs/architecture.md): every module imports on its own in a fresh
process (no import cycle, whatever is imported first), no module imports another's private
names, the analysis layer and the figure pipeline do not need FiPy, and only the runner's
path switches FiPy's speed-ups on."""
import ast
import os
import pkgutil
import subprocess
import sys

import pytest

import cavities

PACKAGE = os.path.dirname(cavities.__file__)
#: every module but __main__ (which runs the command line)
MODULES = sorted(m.name for m in pkgutil.walk_packages([PACKAGE], "cavities.") if m.name != "cavities.__main__")


def _fresh(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_every_module_imports_alone_in_a_fresh_process():
    assert "cavities.figures.chapter4" in MODULES and "cavities.analysis.collapse_summary" in MODULES
    import concurrent.futures as cf

    def imports_alone(name):  # four interpreters at a time, not ~40 beside the deadline tests
        proc = subprocess.run([sys.executable, "-c", f"import {name}"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True, timeout=300)
        return name, proc.returncode, proc.stderr

    failed = {}
    with cf.ThreadPoolExecutor(max_workers=4) as threads:
        for name, code, err in threads.map(imports_alone, MODULES):
            if code:
                failed[name] = err.strip().splitlines()[-1]
    assert not failed, failed


def _sources():
    for root, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                with open(path) as fh:
                    yield os.path.relpath(path, PACKAGE), ast.parse(fh.read())


def test_no_module_imports_a_private_name_of_another():
    found = []
    for path, tree in _sources():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("cavities")):
                found += [f"{path}: from {'.' * node.level}{node.module or ''} import {a.name}"
                          for a in node.names if a.name.startswith("_") and a.name != "__version__"]
    assert not found, found


@pytest.mark.parametrize("module", ["cavities.analysis.stability", "cavities.analysis.collapse_summary",
                                    "cavities.analysis.reduced", "cavities.analysis.toy", "cavities.figures",
                                    "cavities.sweep", "cavities.results", "cavities.errors"])
def test_the_analysis_layer_and_the_figure_pipeline_import_without_fipy(module):
    """Drawing an analytic figure or reading results never patches (or loads) FiPy."""
    proc = _fresh(f"import sys, {module}; print('fipy' in sys.modules)")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


#: docs/architecture.md's layers: a module may import its own layer and the ones below
LAYERS = {
    0: ("__init__", "parameters", "physics", "results", "interrupts", "errors", "fipy_env", "cli_options",
        "linalg", "random_fields", "contract", "mechanics"),
    1: ("analysis",),
    2: ("faces", "fipy_fast", "terms", "solvers"),
    3: ("domains", "models", "stepper", "trackers"),
    4: ("scenes", "runner"),
    5: ("sweep", "study", "figures", "cli", "__main__"),
}


def _layer(module):
    """Layer of ``cavities.<top>...`` by its first component."""
    top = module.split(".")[1] if module.startswith("cavities.") else module
    for layer, names in LAYERS.items():
        if top in names:
            return layer
    raise AssertionError(f"module {module} is in no layer of docs/architecture.md")


def _imports(path, tree):
    """(imported cavities module, line) of every import in a module, lazy ones included."""
    parts = ["cavities"] + path[:-3].split(os.sep)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    package = parts if path.endswith("__init__.py") else parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod == "cavities" or mod.startswith("cavities."):
                if mod == "cavities" or mod.count(".") == 0:
                    for a in node.names:
                        if a.name != "__version__":
                            yield f"cavities.{a.name}", node.lineno
                else:
                    yield mod, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("cavities."):
                    yield a.name, node.lineno


def test_no_two_parts_of_the_package_import_each_other():
    """No import cycle between the package's top-level parts (modules, or subpackages as one),
    lazy imports included: ``cli`` and ``figures.chapters`` used to import each other (through
    ``add_figure_options``, now in ``cli_options``)."""
    top = lambda mod: mod.split(".")[1] if mod.startswith("cavities.") else mod
    edges = set()
    for path, tree in _sources():
        here = path.split(os.sep)[0].removesuffix(".py")
        edges.update((here, top(mod)) for mod, _ in _imports(path, tree) if top(mod) != here)
    both = sorted({tuple(sorted(e)) for e in edges if e[::-1] in edges})
    assert not both, both


def test_no_module_imports_a_higher_layer():
    found = []
    for path, tree in _sources():
        here = _layer("cavities." + path.split(os.sep)[0].removesuffix(".py"))
        for mod, line in _imports(path, tree):
            if _layer(mod) > here:
                found.append(f"{path}:{line} (layer {here}) imports {mod} (layer {_layer(mod)})")
    assert not found, found
