"""Which names cannot be a global C++ namespace next to the headers that a BT.CPP export
includes: found by asking the C++ compiler, not typed in.  The BT.CPP backend's header
opens ``namespace NAME`` at global scope after ``<behaviortree_cpp/bt_factory.h>``, whose
standard headers declare C functions, types and variables there (``sin``, ``printf``,
``time``, ``index``, ``stat``, …) and define object-like macros (``EOF``, ``NULL``, and in
GNU mode ``linux`` and ``unix``): any of those names gives a header that does not compile.

    python tests/cpp_names.py [-I BTCPP/include]   # adds g++'s clashes to compiler/backends/_cpp_names.py

tests/test_export_btcpp.py checks, where g++ is installed, that the list holds every
clash this compiler finds.
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIST = ROOT / "compiler" / "backends" / "_cpp_names.py"

# The standard headers that BehaviorTree.CPP 4.10's headers include (every ``#include <…>``
# under include/behaviortree_cpp/, its bundled third-party headers too, less those for
# Windows or newer standards than C++17), which cover the generated header's own.
HEADERS = (
    "algorithm any array assert.h atomic cassert cctype cerrno charconv chrono clocale cmath condition_variable "
    "cstddef cstdint cstdio cstdlib cstring cxxabi.h deque exception filesystem forward_list functional future "
    "initializer_list iomanip ios iosfwd iostream istream iterator limits list map memory mutex new numeric optional "
    "ostream queue random set shared_mutex stdexcept stdint.h string string_view system_error thread tuple "
    "type_traits typeindex typeinfo unordered_map utility valarray variant vector"
).split()
IDENTIFIER = re.compile(r"\b[A-Za-z_][A-Za-z0-9_]*\b")
RESERVED = re.compile(r"_")  # check_identifier refuses these already


def _run(compiler: str, args: list, source: str) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "names.cpp"
        path.write_text(source, encoding="utf-8")
        return subprocess.run([compiler, "-std=gnu++17", *args, str(path)], capture_output=True, text=True)


def _failing(compiler: str, args: list, head: str, lines: list) -> set:
    """The indices of ``lines`` (one declaration each, after ``head``) that the compiler
    reports an error on."""
    first = head.count("\n") + 1
    errors = _run(compiler, [*args, "-fsyntax-only", "-fmax-errors=0"], head + "".join(f"{line}\n" for line in lines)).stderr
    return {int(m) - first for m in re.findall(r"names\.cpp:(\d+):\d+: error:", errors)}


def clashes(compiler: str = "g++", include: str | None = None) -> set:
    """Every identifier a user could give (``check_identifier`` allows it) that cannot be
    the header's namespace: the object-like macros after the headers, the names that the
    compiler refuses ``namespace NAME {}`` for (a function, type or variable of that name
    is declared at global scope), and the namespaces already there (``std``, ``BT``, …),
    which the header would reopen.  ``include``: a BehaviorTree.CPP include folder, whose
    ``bt_factory.h`` is then included too."""
    from btc.compiler.backends.c import C_KEYWORDS, CPP_KEYWORDS

    head = "".join(f"#include <{h}>\n" for h in HEADERS)
    args = []
    if include:
        head += "#include <behaviortree_cpp/bt_factory.h>\n"
        args = [f"-I{include}"]
    macros = set()
    for line in _run(compiler, [*args, "-dM", "-E"], head).stdout.splitlines():
        m = re.match(r"#define ([A-Za-z_][A-Za-z0-9_]*)(\(?)", line)
        if m and not m.group(2) and not RESERVED.match(m.group(1)):
            macros.add(m.group(1))
    tokens = set(IDENTIFIER.findall(_run(compiler, [*args, "-E", "-P"], head).stdout))
    candidates = sorted(n for n in tokens - macros - C_KEYWORDS - CPP_KEYWORDS if not RESERVED.match(n))
    refused = _failing(compiler, args, head, [f"namespace {n} {{}}" for n in candidates])
    not_namespaces = _failing(compiler, args, head, [f"namespace btc_probe_{k} = {n};" for k, n in enumerate(candidates)])
    return macros | {n for k, n in enumerate(candidates) if k in refused or k not in not_namespaces}


def main() -> None:
    import argparse

    from btc.compiler.backends._cpp_names import CPP_GLOBAL_NAMES

    ap = argparse.ArgumentParser(description="Add a C++ compiler's namespace clashes to compiler/backends/_cpp_names.py.")
    ap.add_argument("--compiler", default="g++")
    ap.add_argument("-I", dest="include", default=None, help="a BehaviorTree.CPP include folder (its bt_factory.h is included too)")
    args = ap.parse_args()
    names = sorted(CPP_GLOBAL_NAMES | clashes(args.compiler, args.include))
    text = LIST.read_text(encoding="utf-8")
    head = text[: text.index("CPP_GLOBAL_NAMES = frozenset(\n")]
    body, line = [], ""
    for n in names:
        if len(line) + len(n) + 1 > 110:
            body.append(line.rstrip())
            line = ""
        line += n + " "
    body.append(line.rstrip())
    LIST.write_text(head + 'CPP_GLOBAL_NAMES = frozenset(\n    """\n' + "\n".join(f"    {b}" for b in body) + '\n    """.split()\n)\n')
    print(f"{LIST.relative_to(ROOT)}: {len(names)} names")


if __name__ == "__main__":
    main()
