"""One name per equation (docs/architecture.md, "Names in the core"): fast checks of the rule."""
import ast
import itertools
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the core's modules: those of spm_control and spm_sim and of their core packages (e.g.
#: spm_control/controllers/), not the ROS layer (nodes) nor the tools
CORE = sorted(p for pkg in ('spm_control', 'spm_sim') for p in (ROOT / pkg).rglob('*.py')
              if not {'nodes', 'tools'} & set(p.relative_to(ROOT / pkg).parts))


def functions(paths=CORE) -> dict:
    """Module-level function name -> (file, is a kernel) of the core modules."""
    out = {}
    for path in paths:
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                kernel = any('kernel' in ast.unparse(d) for d in node.decorator_list)
                out[node.name] = (path.name, kernel)
    return out


def one_letter_apart(a: str, b: str) -> bool:
    """True when b is a (6 letters or more) with one letter inserted (rate_matrix, rates_matrix).

    A digit is not a letter: ``cross3`` (on scalars) is not ``cross`` (on arrays).
    """
    if len(a) < 6 or len(b) != len(a) + 1:
        return False
    return any(b[:i] + b[i + 1:] == a and b[i].isalpha() for i in range(len(b)))


def near_pairs(names) -> list:
    """The pairs of names one letter apart."""
    return [(a, b) for a, b in itertools.permutations(sorted(names), 2)
            if one_letter_apart(a.strip('_'), b.strip('_'))]


def test_no_two_functions_of_the_core_differ_by_one_letter():
    assert not near_pairs(functions()), near_pairs(functions())


def test_the_letter_check_can_fail():
    assert near_pairs(['rate_matrix', 'rates_matrix', 'ipk']) == [('rate_matrix', 'rates_matrix')]


def test_no_kernel_has_the_name_of_a_public_function():
    funcs = functions()
    kernels = {n for n, (_, k) in funcs.items() if k}
    public = {n for n, (_, k) in funcs.items() if not k and not n.startswith('_')}
    assert not kernels & public


def test_the_kinematics_table_pairs_each_public_function_with_its_kernel():
    """Every row of kinematics' table names existing functions; a 1:1 kernel is public + _of."""
    import spm_control.kinematics as kin
    rows = re.findall(r'^(\w[\w, ]*?)\s{2,}(\w+)[^\n]*$',
                      kin.__doc__.split('=====\n', 2)[2], re.M)
    assert len(rows) >= 15, rows
    for public, kernel in rows:
        for name in public.split(', '):
            assert callable(getattr(kin, name)), name
        assert callable(getattr(kin, kernel)), kernel
        if kernel.endswith('_of') and ', ' not in public and public != 'ipk':
            assert kernel in (public + '_of', 'base_geometric_jacobian_of'), (public, kernel)


#: where a controller's name may be written as a string: the tuple of
#: spm_control/controllers/base.py
NAME_SOURCES = ['spm_control', 'spm_sim', 'launch']


def literal_controller_names(path: Path) -> list:
    """(line, name) of every string constant that is exactly a controller's name."""
    from spm_control.controllers import CONTROLLER_NAMES
    tree = ast.parse(path.read_text())
    skip = set()
    for node in ast.walk(tree):   # the tuple itself: CONTROLLER_NAMES = (...); and __all__,
        #                           where 'C1' names the constant C1 of a package's API
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', '') in ('CONTROLLER_NAMES',
                                                                         '__all__')
                                                for t in node.targets):
            skip |= {id(n) for n in ast.walk(node.value)}
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and n.value in CONTROLLER_NAMES and id(n) not in skip]


def test_controller_names_are_written_once():
    bad = [f'{p.relative_to(ROOT)}:{line}: {name!r}'
           for src in NAME_SOURCES for p in sorted((ROOT / src).rglob('*.py'))
           for line, name in literal_controller_names(p)]
    assert not bad, 'use spm_control.controllers.C1 ... (CONTROLLER_NAMES):\n' + '\n'.join(bad)


def test_the_name_check_can_fail(tmp_path):
    f = tmp_path / 'x.py'
    f.write_text("CONTROLLER_NAMES = ('C1', 'C2', 'C3', 'C4')\nif c == 'C4':\n    pass\n"
                 "__all__ = ['C1']\nnames = ['C2']\n")
    assert literal_controller_names(f) == [(2, 'C4'), (5, 'C2')]
