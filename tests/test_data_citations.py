"""Every ``[paper]`` tag in ``src/dualdome/data`` is checked against the paper's text.

A tag must cite at least one section (``Sec. 2.3``, ``Sec. 8.1/8.4``, ``Sec. 1 and 8``) or
table (``Table 1``) that exists in the paper, and must carry something checkable there:
every quotation on the tag ("...", split at an ellipsis) must appear in the cited sections'
text; on a line ``key = number`` the number must be the quotation's (when it holds numbers)
or, without a quotation, appear in the cited text. A tag with neither fails. The comparison
normalizes the paper's OCR/LaTeX (``$\\pm 1~g$`` -> ``+-1 g``, dashes and hyphens,
``\\frac{1}{2}`` -> ``1/2``, thousands commas, footnote marks, spaces before punctuation)
and case; nothing else.

The paper is the project's specification (``shared/paper``, beside the repository); the
test looks for it upward from here or at ``$DUALDOME_PAPER``.
"""

import os
import re
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / "src" / "dualdome" / "data"
PAPER_NAME = "dual-wide-angle-visual-cue-simulator.txt"


def paper_path() -> Path | None:
    if os.environ.get("DUALDOME_PAPER"):
        return Path(os.environ["DUALDOME_PAPER"])
    for parent in Path(__file__).resolve().parents:
        p = parent / "shared" / "paper" / PAPER_NAME
        if p.exists():
            return p
    return None


def normalize(text: str) -> str:
    t = re.sub(r"<sup>[^<]*</sup>", " ", text)               # footnote marks are not numbers
    t = t.replace("\\pm", "+-").replace("±", "+-").replace("–", "-").replace("—", "-")
    t = re.sub(r"\\frac\{(\d+)\}\{(\d+)\}", r"\1/\2", t)
    t = re.sub(r"\{\\rm\s*([^}]*)\}", r"\1", t)
    t = t.replace("$", " ").replace("~", " ").replace("°", " deg ").replace("\\", " ")
    t = re.sub(r"(?<=\d),(?=\d{3})", "", t)             # 45,000 -> 45000
    t = re.sub(r"\+-\s+", "+-", t)
    t = re.sub(r"(?<=\d)-(?=\d)", " ", t)                  # ranges: 300-45000
    t = t.replace("-", "")                                  # hyphenation and OCR ("40ft-diam")
    t = re.sub(r"\s+([.,;:])", r"\1", t)                    # "20 Hz ." after the LaTeX
    return re.sub(r"\s+", " ", t).strip().lower()


def sections(text: str) -> dict[str, str]:
    """Section number -> its text (a section holds its subsections); 'Table N' -> the table's text."""
    heads = [(m.start(), m.group(1)) for m in re.finditer(r"^#+\s*(\d+(?:\.\d+)?)\.?\s+\S", text, re.M)]
    out: dict[str, str] = {}
    for i, (start, num) in enumerate(heads):
        end = len(text)
        for later_start, later in heads[i + 1:]:
            if not (later.startswith(num + ".") and "." not in num):
                end = later_start
                break
        out[num] = text[start:end]
    for m in re.finditer(r"^Table (\d+) .*$", text, re.M):
        # the table: its title line and the rows that follow it
        rows = text[m.start():].split("\n\n")[0:3]
        out[f"Table {m.group(1)}"] = "\n".join(rows)
    return out


def tags(path: Path):
    """(line number, tag text, the key = value line or None) for every [paper] tag in a data file."""
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        pos = line.find("[paper]")
        if pos < 0 or re.match(r"^#\s+\[paper\]\s{2,}", line):      # the provenance key's definition
            continue
        tag = line[pos + len("[paper]"):]
        j = i
        while tag.count('"') % 2 == 1 and j + 1 < len(lines):        # a quotation running on
            j += 1
            tag += " " + lines[j].lstrip("# ").strip()
        code = line.split("#", 1)[0].strip()
        yield i + 1, tag, code if "=" in code else None


def cited(tag: str) -> list[str]:
    refs = []
    for m in re.finditer(r"Sec\.\s*(\d+(?:\.\d+)?(?:\s*(?:/|and)\s*\d+(?:\.\d+)?)*)", tag):
        refs += re.split(r"\s*(?:/|and)\s*", m.group(1))
    refs += [f"Table {n}" for n in re.findall(r"Table (\d+)", tag)]
    return refs


def numbers(text: str) -> set[float]:
    out = set()
    for m in re.finditer(r"(\d+(?:\.\d+)?)(?:/(\d+))?", text):
        out.add(float(m.group(1)) / float(m.group(2)) if m.group(2) else float(m.group(1)))
    return out


def check_tag(tag: str, code: str | None, paper: dict[str, str]) -> str | None:
    """None if the tag holds up against the paper, else what is wrong."""
    refs = cited(tag)
    if not refs:
        return "cites no section or table"
    missing = [r for r in refs if r not in paper]
    if missing:
        return f"cites {missing}, not in the paper"
    text = normalize(" ".join(paper[r] for r in refs))
    quotes = re.findall(r'"([^"]+)"', tag)
    for q in quotes:
        for part in re.split(r"\.\.\.|…", q):
            if normalize(part) and normalize(part) not in text:
                return f"quotes {part.strip()!r}, not in {refs}"
    value = code.split("=", 1)[1].strip() if code else ""
    try:
        number = abs(float(value))
    except ValueError:
        return None if quotes else "has neither a quotation nor a number to check"
    # The number must be the paper's: in the quotation when that holds numbers, else in the text.
    # (A quotation without numbers, "from directly overhead" for 90 deg, is its own evidence.)
    quoted = numbers(normalize(" ".join(quotes)))
    if quotes and not quoted:
        return None
    if not any(abs(number - n) <= 1e-9 * max(1.0, n) for n in (quoted or numbers(text))):
        return f"value {value} is not the number of {('the quotation' if quoted else refs)}"
    return None


@pytest.fixture(scope="module")
def paper():
    path = paper_path()
    if path is None or not path.exists():
        pytest.skip(f"the paper ({PAPER_NAME}) is not beside the repository; set DUALDOME_PAPER")
    return sections(path.read_text(encoding="utf-8"))


def test_the_check_finds_the_papers_sections(paper):
    for sec in ("1", "2.2", "2.3", "2.4", "8.1", "8.2", "8.4", "9", "Table 1", "Table 2"):
        assert sec in paper
    assert "buffet" in normalize(paper["2.2"]) and "buffet system" not in normalize(paper["2.3"])
    assert "25 rad/sec" in normalize(paper["8"]) and "25 rad/sec" in normalize(paper["8.2"])


def test_the_check_can_fail(paper):
    """Slips of the kinds the audit found are caught."""
    assert check_tag(' Sec. 2.3, "The buffet system is capable of producing accelerations"', None, paper)
    assert check_tag(" Sec. 8.2", "damping_ratio = 0.8", paper)
    assert check_tag(' Sec. 9, "modified by a first-order lag"', "onset_lag_s = 1.0", paper)
    assert check_tag(' Sec. 8.4, "modified by a first-order lag"', "onset_lag_s = 1.0", paper) is None
    assert check_tag(" Sec. 12.1", "x = 25.0", paper)
    assert check_tag(" rotary hydraulic", 'kind = "hydraulic"', paper)
    assert check_tag(' Sec. 2.2, "accelerations up to +-1 g"', "max_accel_g = 2.0", paper)
    assert check_tag(' Sec. 2.2, "capable of producing accelerations up to +-1 g"', "max_accel_g = 1.0", paper) is None


def test_every_paper_tag_in_the_data_files_holds(paper):
    files = sorted(DATA.glob("*.toml")) + sorted(DATA.glob("*/*.toml"))
    checked, problems = 0, []
    for path in files:
        for line_no, tag, code in tags(path):
            checked += 1
            problem = check_tag(tag, code, paper)
            if problem:
                problems.append(f"{path.relative_to(DATA)}:{line_no}: [paper]{tag.strip()[:60]!r}: {problem}")
    assert checked >= 20
    assert not problems, "\n".join(problems)
