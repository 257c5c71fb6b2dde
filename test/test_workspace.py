"""The workspace is what ARCHITECTURE.md fixes: six ament_python packages colcon sees as ROS."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ['roboturb_bringup', 'roboturb_description', 'roboturb_ik', 'roboturb_msgs_py',
            'roboturb_planner', 'roboturb_sim']


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_validates_as_format_3_ament_python(package):
    pkg = parse_package(str(ROOT / 'src' / package / 'package.xml'))  # raises on invalid
    assert pkg.package_format == 3
    assert pkg.get_build_type() == 'ament_python'
    assert '@' in pkg.maintainers[0].email
    assert (ROOT / 'src' / package / 'resource' / package).is_file()


def test_colcon_list_sees_ros_ament_python_packages():
    out = subprocess.run(['colcon', 'list', '--base-paths', 'src'], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.split('\n')
    rows = sorted(line.split()[0:3:2] for line in out if line.strip())
    assert rows == [[p, '(ros.ament_python)'] for p in PACKAGES]


@pytest.mark.parametrize('package', PACKAGES)
def test_packages_are_installed_in_the_ament_index(package):
    prefixes = os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    marker = [Path(p) / 'share/ament_index/resource_index/packages' / package for p in prefixes]
    assert any(m.is_file() for m in marker), f'{package} not in AMENT_PREFIX_PATH {prefixes}'


def test_simulated_hardware_imports_neither_planner_nor_ik():
    sim = ROOT / 'src' / 'roboturb_sim'
    found = [f'{f.relative_to(ROOT)}:{k + 1}' for f in sim.rglob('*.py')
             for k, line in enumerate(f.read_text().splitlines())
             if 'roboturb_planner' in line or 'roboturb_ik' in line]
    assert not found, found


def test_lower_packages_never_import_higher_ones():
    order = ['roboturb_msgs_py', 'roboturb_description', 'roboturb_planner', 'roboturb_ik',
             'roboturb_sim', 'roboturb_bringup']
    level = {p: k for k, p in enumerate(order)}
    level['roboturb_planner'] = level['roboturb_ik'] = level['roboturb_sim'] = 2
    bad = []
    for pkg in order:
        for f in (ROOT / 'src' / pkg / pkg).rglob('*.py'):
            for line in f.read_text().splitlines():
                words = line.replace(',', ' ').split()
                if words[:1] in (['from'], ['import']) and len(words) > 1:
                    other = words[1].split('.')[0]
                    if other in level and other != pkg and level[other] >= level[pkg]:
                        bad.append(f'{f.relative_to(ROOT)}: {line.strip()}')
    assert not bad, bad


def test_parameter_files_are_generated_from_the_settings():
    r = subprocess.run([sys.executable, '-m', 'roboturb_bringup.config_files', '--check'],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


# import name -> rosdep key; PyPI-only libraries (no rosdep key) are pinned in
# requirements.txt and named in a package.xml comment "PyPI: <distribution> ..."
ROSDEP = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
          'llvmlite': 'python3-llvmlite', 'matplotlib': 'python3-matplotlib',
          'PIL': 'python3-pil', 'yaml': 'python3-yaml', 'pytest': 'python3-pytest',
          'hypothesis': 'python3-hypothesis', 'trimesh': 'python3-trimesh'}
PYPI = {'mcap': 'mcap', 'mcap_ros2': 'mcap-ros2-support', 'foxglove': 'foxglove-sdk',
        'coal': 'coal', 'stl': 'numpy-stl'}
# declared for what they run, not import: the nodes bringup starts, ament's build type
RUN_ONLY = {'roboturb_bringup': {'roboturb_planner', 'roboturb_ik', 'roboturb_sim'}}


def _imports(files) -> set[str]:
    import ast
    out = set()
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                out |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.add(node.module.split('.')[0])
    return out - set(sys.stdlib_module_names) - {'setuptools'}


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared_and_every_declaration_used(package):
    """package.xml tells the truth: each module imported by the package's code is an
    exec_depend (by its rosdep key, or named as a PyPI library), each one imported only by its
    tests a test_depend, and nothing is declared that nothing imports or runs."""
    folder = ROOT / 'src' / package
    pkg = parse_package(str(folder / 'package.xml'))
    text = (folder / 'package.xml').read_text()
    requirements = (ROOT / 'requirements.txt').read_text()
    code = [f for f in folder.rglob('*.py') if 'test' not in f.relative_to(folder).parts]
    tests = [f for f in folder.rglob('*.py') if 'test' in f.relative_to(folder).parts]
    runtime = {d.name for d in pkg.exec_depends}
    testing = {d.name for d in pkg.test_depends} | runtime

    def key(module):
        return ROSDEP.get(module, module)

    faults = []
    used = set()
    helpers = {f.stem for f in tests}          # the tests' own modules (an oracle, a fixture)
    for modules, declared, what in ((_imports(code) - {package}, runtime, 'exec_depend'),
                                    (_imports(tests) - {package} - helpers, testing,
                                     'test_depend')):
        for m in sorted(modules):
            if m in PYPI:
                if 'PyPI: ' not in text or PYPI[m] not in text or \
                        f'{PYPI[m]}==' not in requirements:
                    faults.append(f'{m}: a PyPI library not named in package.xml / pinned')
                continue
            used.add(key(m))
            if key(m) not in declared:
                faults.append(f'{m}: imported, no {what} {key(m)}')
    unused = (runtime | {d.name for d in pkg.test_depends}) - used - RUN_ONLY.get(package, set())
    faults += [f'{k}: declared, never imported' for k in sorted(unused)]
    assert not faults, faults


@pytest.mark.parametrize('package', PACKAGES)
def test_the_readme_module_table_matches_the_tree(package):
    """The README's row for a package names each of its modules (a newcomer's map), and every
    .py file it names exists in the package."""
    import re
    rows = [line for line in (ROOT / 'README.md').read_text().splitlines()
            if line.startswith(f'| `{package}` |')]
    assert len(rows) == 1, f'{package}: {len(rows)} rows in the module table'
    named = {n.split('/')[-1] for n in re.findall(r'([\w/.]+\.py)\b', rows[0])}
    folder = ROOT / 'src' / package
    modules = {f.name for f in (folder / package).rglob('*.py')
               if f.name not in ('__init__.py', '__main__.py')}
    present = {f.name for f in folder.rglob('*.py')}
    assert not modules - named, f'{package}: not in the README: {sorted(modules - named)}'
    assert not named - present, f'{package}: named but absent: {sorted(named - present)}'


def _module_imports(package: str) -> dict[str, set[str]]:
    """Each module of a package (dotted, under the package) -> the package's modules it
    imports, at the top or inside a function (relative or absolute)."""
    import ast
    base = ROOT / 'src' / package / package
    mods = {'.'.join(p.relative_to(base).with_suffix('').parts): p for p in base.rglob('*.py')}
    mods = {k.removesuffix('.__init__'): v for k, v in mods.items()}
    out = {}
    for name, path in mods.items():
        here = name.split('.')[:-1] if path.name != '__init__.py' else name.split('.')
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = here[:len(here) - node.level + 1] + (node.module or '').split('.')
                elif (node.module or '').split('.')[0] == package:
                    parts = node.module.split('.')[1:]
                else:
                    continue
                target = '.'.join(x for x in parts if x)
                for alias in node.names:       # ``from . import figures`` names a module
                    sub = f'{target}.{alias.name}' if target else alias.name
                    found.add(sub if sub in mods else target)
        out[name] = {m for m in found if m in mods and m != name}
    return out


@pytest.mark.parametrize('package', PACKAGES)
def test_no_import_circle_within_a_package(package):
    """Modules import each other one way: a newcomer reads a module after what it imports
    (function-level imports count; they are how circles hide)."""
    graph = _module_imports(package)
    state: dict[str, int] = {}
    circles = []

    def visit(m, path):
        state[m] = 1
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                circles.append(path[path.index(n):] + [n] if n in path else [m, n])
            elif n not in state:
                visit(n, path + [n])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, circles


def test_production_code_imports_no_study_code():
    """The studies (roboturb_bringup/studies: the seeds' figures, the chapter-3 baselines,
    the reciprocal-screw analysis, the force laws only they use) import the nodes' packages;
    no module outside them imports a study (the other packages never import bringup at all:
    test_lower_packages_never_import_higher_ones)."""
    graph = _module_imports('roboturb_bringup')
    faults = {m: sorted(n for n in used if n.split('.')[0] == 'studies')
              for m, used in graph.items() if m.split('.')[0] != 'studies'}
    assert not {m: n for m, n in faults.items() if n}


def test_no_function_in_the_packages_is_longer_than_80_lines():
    """A function a reviewer reads at once: at most 80 lines from its def to its last line
    (the lint's PLR0913 keeps its parameters to 10)."""
    import ast
    long = []
    for package in PACKAGES:
        for path in sorted((ROOT / 'src' / package / package).rglob('*.py')):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > 80:
                        long.append(f'{path.relative_to(ROOT)}:{node.lineno} {node.name} '
                                    f'({lines} lines)')
    assert not long, long


def test_no_module_in_the_packages_is_longer_than_600_lines():
    """A module a newcomer reads in one sitting: at most 600 lines (issue 24's bound for the IK,
    kept by every package)."""
    long = [f'{path.relative_to(ROOT)} ({n} lines)' for package in PACKAGES
            for path in sorted((ROOT / 'src' / package / package).rglob('*.py'))
            if (n := len(path.read_text().splitlines())) > 600]
    assert not long, long


def _decorator_names(node) -> set[str]:
    """The names a function's decorators call or are (``inner``, ``njit``, ``kernel``, ...)."""
    import ast
    names = set()
    for d in node.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        names.add(d.attr if isinstance(d, ast.Attribute) else getattr(d, 'id', ''))
    return names


COMPILED = {'njit', 'jit', 'kernel', 'inner'}


def _bound_names(tree, modules: set[str]) -> dict[str, tuple]:
    """What a module's imported names are: alias -> (module,) for a module, (module, name) for
    a name from a module (modules by their last dotted part: ``decision_kernel``; ``modules``:
    the tree's, to tell ``from package import module`` from ``from module import name``).
    """
    import ast
    bound = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                bound[a.asname or a.name.split('.')[0]] = (a.name.split('.')[-1],)
        elif isinstance(node, ast.ImportFrom):
            for a in node.names:
                if node.module is None or a.name in modules:  # from . import decision_kernel
                    bound[a.asname or a.name] = (a.name,)
                else:                                          # from .network_kernel import x
                    bound[a.asname or a.name] = (node.module.split('.')[-1], a.name)
    return bound


def _python_calls(tree, module: str, modules: set[str]):
    """(line, (module, function)) of every call Python code in ``module`` makes to a function
    of a module it imports or of its own, at module level and in functions that are not
    compiled (a compiled function's calls are compiled calls).
    """
    import ast
    bound, found = _bound_names(tree, modules), []

    def target(f):
        if isinstance(f, ast.Name):
            return bound.get(f.id, (module, f.id))
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
            owner = bound.get(f.value.id)
            if owner is not None and len(owner) == 1:
                return owner[0], f.attr
        return None

    def visit(node, compiled):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            compiled = bool(_decorator_names(node) & COMPILED)
        if isinstance(node, ast.Call) and not compiled and target(node.func):
            found.append((node.lineno, target(node.func)))
        for child in ast.iter_child_nodes(node):
            visit(child, compiled)
    visit(tree, False)
    return found


def test_inner_kernels_are_not_called_from_python():
    """A kernel compiled with ``roboturb_description.jit.inner`` has no CPython wrapper: numba
    crashes the interpreter (a segmentation fault, no traceback) when Python calls it. No Python
    code in the packages, their tests, the workspace tests or bench/ calls one (by its module's
    name, an alias of it, or a name imported from it).
    """
    import ast
    files = sorted(p for p in (ROOT / 'src').rglob('*.py') if 'build' not in p.parts)
    files += sorted((ROOT / 'test').rglob('*.py')) + sorted((ROOT / 'bench').rglob('*.py'))
    trees = {path: ast.parse(path.read_text()) for path in files}
    modules = {path.stem for path in files}
    inner = {(path.stem, node.name) for path, tree in trees.items() for node in tree.body
             if isinstance(node, ast.FunctionDef) and 'inner' in _decorator_names(node)}
    assert inner, 'no inner kernel found: the test would pass on anything'
    calls = [f'{path.relative_to(ROOT)}:{line} calls {".".join(fn)}'
             for path, tree in trees.items()
             for line, fn in _python_calls(tree, path.stem, modules) if fn in inner]
    assert not calls, calls


def test_the_clone_carries_the_contract_and_the_seeds_index():
    """docs/ holds the contract and the seeds' index; beside ../shared they are its copies."""
    copies = {'ARCHITECTURE.md': ('ARCHITECTURE.md', 'message contract'),
              'seeds_index.md': ('seeds/README.md', 'eq.')}
    for name, (source, mark) in copies.items():
        text = (ROOT / 'docs' / name).read_text()
        assert mark in text and len(text) > 2000, name
        shared = ROOT.parent / 'shared' / source
        if shared.is_file():
            assert text == shared.read_text(), f'docs/{name} differs from ../shared/{source}'


def _kernel_caches():
    import importlib.util
    spec = importlib.util.spec_from_file_location('kernel_caches',
                                                  ROOT / 'scripts' / 'kernel_caches.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_numba_caches_are_kept_exactly_while_no_kernel_package_module_changed(tmp_path):
    """scripts/kernel_caches.py: a package's key follows its modules and its dependencies'
    (package.xml), not its tests; a change in a dependency changes the dependents' keys."""
    kc = _kernel_caches()
    deps = {'roboturb_a': [], 'roboturb_b': ['roboturb_a'], 'roboturb_c': []}
    for name, runs_on in deps.items():
        (tmp_path / 'src' / name / name).mkdir(parents=True)
        (tmp_path / 'src' / name / 'test').mkdir()
        (tmp_path / 'src' / name / name / 'mod.py').write_text(f'X = "{name}"\n')
        (tmp_path / 'src' / name / 'test' / 'test_mod.py').write_text('')
        (tmp_path / 'src' / name / 'package.xml').write_text(
            '<package format="3">' + ''.join(f'<exec_depend>{d}</exec_depend>' for d in runs_on)
            + '<test_depend>roboturb_c</test_depend></package>')
    assert kc.packages(tmp_path) == {'roboturb_a': [], 'roboturb_b': ['roboturb_a'],
                                     'roboturb_c': []}
    before = kc.keys(tmp_path)
    (tmp_path / 'src' / 'roboturb_a' / 'test' / 'test_mod.py').write_text('# a test changed\n')
    assert kc.keys(tmp_path) == before
    (tmp_path / 'src' / 'roboturb_a' / 'roboturb_a' / 'mod.py').write_text('X = 2\n')
    after = kc.keys(tmp_path)
    assert [p for p in before if before[p] != after[p]] == ['roboturb_a', 'roboturb_b']
    (tmp_path / 'src' / 'roboturb_c' / 'roboturb_c' / 'sub').mkdir()
    (tmp_path / 'src' / 'roboturb_c' / 'roboturb_c' / 'sub' / 'new.py').write_text('')
    assert [p for p in after if after[p] != kc.keys(tmp_path)[p]] == ['roboturb_c']


@pytest.mark.parametrize('package', PACKAGES)
def test_every_executable_loads_quietly_on_ctrl_c(package):
    """Each console script is an ``entry.quiet_entry`` (a Ctrl-C while its modules load ends
    it without a traceback), and the function it runs exists."""
    import ast
    import importlib
    tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
    scripts = [ast.literal_eval(kw.value)['console_scripts'] for node in ast.walk(tree)
               if isinstance(node, ast.Call) for kw in node.keywords if kw.arg == 'entry_points']
    for line in [s for group in scripts for s in group]:
        name, target = (part.strip() for part in line.split('='))
        module, attr = target.split(':')
        entry = getattr(importlib.import_module(module), attr)
        assert hasattr(entry, 'target'), f'{package}: {name} = {target} is not a quiet_entry'
        mod, function = entry.target.split(':')
        assert callable(getattr(importlib.import_module(mod), function)), line
