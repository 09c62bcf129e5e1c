"""docs/claims.md, the table of what the docs promise and the tests that
assert it: every test it names exists (and, for cmocka, is registered in
its file's main()), and every row names one or says why not."""

import os
import re

from conftest import REPO

CLAIMS = REPO / "docs" / "claims.md"
# `path::name` (a test function) or `path::"text"` (text in the file) or `path`
REF = re.compile(r"`([\w./+-]+)(?:::(\"[^\"]+\"|\w+))?`")


def rows():
    """(line number, claim, tests cell) of every table row."""
    out = []
    for no, line in enumerate(CLAIMS.read_text().splitlines(), 1):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("|") or len(cells) != 3 or set(cells[0]) <= set("-") \
                or cells[0] == "claim":
            continue
        out.append((no, cells[0], cells[2]))
    return out


def test_every_named_test_exists_and_runs():
    problems = []
    n = 0
    for no, _claim, cell in rows():
        for path, name in REF.findall(cell):
            if "/" not in path:
                continue  # an option or a name in the text, not a file
            n += 1
            f = REPO / path
            where = "docs/claims.md:%d: %s" % (no, path)
            if not f.is_file():
                problems.append("%s: no such file" % where)
                continue
            text = f.read_text(errors="replace")
            if not name:
                continue
            if name.startswith('"'):
                if name[1:-1] not in text:
                    problems.append("%s: no text %s" % (where, name))
            elif path.endswith((".c", ".cpp")):
                if not re.search(r"^static void %s\(void \*\*state\)" % name, text, re.M):
                    problems.append("%s: no cmocka test %s" % (where, name))
                elif "int main(" not in text or \
                        not re.search(r"\(\s*%s\b" % name, text[text.index("int main("):]):
                    problems.append("%s: %s is not registered in main()" % (where, name))
            elif path.endswith(".py"):
                if not re.search(r"^def %s\(" % name, text, re.M):
                    problems.append("%s: no test function %s" % (where, name))
            else:
                problems.append("%s: quote the text to look for (%s)" % (where, name))
    assert n > 100, "only %d test references read: is the table's format still `path::name`?" % n
    assert not problems, "\n".join(problems)


def test_every_claim_names_a_test_or_says_why_not():
    bare = ["docs/claims.md:%d: %s" % (no, claim) for no, claim, cell in rows()
            if not any("/" in p for p, _ in REF.findall(cell)) and "**not asserted:**" not in cell]
    assert len(rows()) > 60
    assert not bare, "rows with no test and no reason:\n" + "\n".join(bare)


def test_the_fuzz_regression_count_is_design_mds():
    """design.md counts the hand-made regression inputs; the folder holds them."""
    m = re.search(r"\((\d+) hand-made edge cases", (REPO / "docs" / "design.md").read_text())
    assert m, "design.md no longer counts the fuzz regressions"
    reg = REPO / "tests" / "fuzz" / "regressions"
    files = [f for _d, _s, fs in os.walk(reg) for f in fs if not f.startswith(".")]
    assert int(m.group(1)) == len(files), (m.group(1), sorted(files))
