"""Reading the text files a user hands to dualdome (scenarios, data files, rate histories).

Every such file must be UTF-8 text. What goes wrong in practice is named in one line:
a file saved as UTF-16 or Latin-1 by an editor, a binary file given by mistake, a file
that cannot be read, TOML nested too deeply for the parser. A UTF-8 byte-order mark (which
some Windows editors write) is accepted and dropped: it carries no meaning in UTF-8.
"""

from __future__ import annotations

import codecs
import tomllib
from pathlib import Path

from .errors import DualdomeInputError

MAX_TEXT_BYTES = 64 * 1024 * 1024    # no scenario or data file is near this; a bigger one is a mistake

_UTF16_BOMS = (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)
_UTF32_BOMS = (codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE)


def decode_text(data: bytes, label: str) -> str:
    """``data`` as UTF-8 text; raise if it is not, the message starting with ``label`` (what the
    data is, e.g. ``"scenario: x.toml"``)."""
    if data.startswith(_UTF32_BOMS):
        raise DualdomeInputError(f"{label} is UTF-32 text; save it as UTF-8")
    if data.startswith(_UTF16_BOMS):
        raise DualdomeInputError(f"{label} is UTF-16 text; save it as UTF-8")
    if b"\x00" in data:
        raise DualdomeInputError(f"{label} is not a text file (it holds NUL bytes)")
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise DualdomeInputError(f"{label} is not UTF-8 text (byte 0x{data[exc.start]:02x} on line "
                                 f"{line}); save it as UTF-8") from None


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of the file ``path``; every failure is one line naming ``what`` (the field
    that named the file, e.g. ``"scenario"`` or ``"stations.A.servo_file"``) and the file."""
    path = Path(path)
    if path.is_dir():
        raise DualdomeInputError(f"{what}: {path} is a folder, not a file")
    try:
        with path.open("rb") as fh:
            data = fh.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise DualdomeInputError(f"{what}: cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_TEXT_BYTES:
        raise DualdomeInputError(f"{what}: {path} is larger than {MAX_TEXT_BYTES // (1024 * 1024)} MiB; "
                                 "not a dualdome file")
    return decode_text(data, f"{what}: {path}")


def parse_toml(text: str, what: str) -> dict:
    """Parse TOML ``text``; a syntax error or absurd nesting is one line naming ``what`` (a field
    and file, e.g. ``"stations.A.servo_file x.toml"``, or just the file)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DualdomeInputError(f"{what}: not valid TOML: {exc}") from None
    except RecursionError:
        raise DualdomeInputError(f"{what}: not valid here: arrays or tables nested too deeply") from None


def load_toml_file(path: str | Path, what: str) -> dict:
    """Read and parse the TOML file ``path``; a failure is one line naming ``what`` (the field that
    named the file) and the file (see :func:`read_text_file`, :func:`parse_toml`)."""
    return parse_toml(read_text_file(path, what), f"{what}: {Path(path)}")
