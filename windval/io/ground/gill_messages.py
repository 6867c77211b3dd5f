"""Gill WindSonic message parser: raw serial bytes -> message records.

Gill polar and UV messages (CSV or fixed-field) and NMEA MWV sentences, with their
host time prefixes, checksums and the non-message lines (banner, echoes, configuration
dialogue) classified. Parsing is vectorised: the lines of each frequent length are
checked against a template and decoded with numpy digit arithmetic, the rest go through
one compiled regular expression; both paths give identical results. Nothing here
decides what is kept: :mod:`~windval.io.ground.gill_windsonic` does.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from windval.io.stamps import SIGNS, STAMP, ZONE_TOKEN, compose_ns, zone_hours

__all__ = [
    "MIN_TEMPLATE_LINES",
    "MessageBlock",
    "ParsedMessages",
    "gill_checksum",
    "nmea_checksum",
    "parse_messages",
]


#: Lines of one length needed before a fixed-layout template is tried (tests lower it).
MIN_TEMPLATE_LINES = 64


_MAX_TEMPLATES = 12


_CHUNK_ROWS = 1 << 14


_NUM = r"(?:[+-]?\d{1,5}(?:\.\d{1,4})?)?"


_GILL_RE = (
    r"\x02(?P<gbody>(?P<addr>[A-Z]),(?P<f1>" + _NUM + r"),(?P<f2>" + _NUM + r"),"
    r"(?P<unit>[A-Za-z]),(?P<status>[0-9A-Za-z]{2}),)\x03(?P<gcs>[0-9A-Fa-f]{2})?"
)


_NMEA_RE = (
    r"\$(?P<nbody>(?P<talker>[A-Z]{2})MWV,(?P<angle>" + _NUM + r"),(?P<ref>[RT]),"
    r"(?P<nspeed>" + _NUM + r"),(?P<nunit>[A-Za-z]),(?P<nstatus>[0-9A-Za-z]{1,2}))"
    r"(?:\*(?P<ncs>[0-9A-Fa-f]{2}))?"
)


_MSG_RE = r"(?P<pre>[^\x02$\n]*)(?:" + _GILL_RE + "|" + _NMEA_RE + r")[ \t]*"


_LINE = re.compile(_MSG_RE)


_LINES = re.compile(r"^(?:" + _MSG_RE + r"|(?P<other>.*))$", re.MULTILINE)


_G = {name: i - 1 for name, i in _LINES.groupindex.items()}


_SPECIAL = re.compile(  # the sensor prints these in this case
    r"WINDSONIC|CONFIGURATION MODE|\*FAIL\*|\*PASS\*|Gill Instruments|CHECKSUM|ALIGNMENT|"
    r"FIRMWARE"
)


_CONFIG = re.compile(r"(?:[A-Z]\d{1,4},){3,}|\*[A-Z]?$|[A-Z]\d{1,4}$")


_ECHO = re.compile(r"^[?!&*]{0,3}[A-Z]?[?!&*]{0,3}$")


_REST_STRIP = " \t,;|[]()"


# byte-class lookup tables for the fixed-layout fast path
_IS_DIGIT = np.zeros(256, bool)


_IS_DIGIT[48:58] = True


_IS_SIGN = np.zeros(256, bool)


_IS_SIGN[[ord("+"), ord("-")]] = True


_IS_ALNUM = _IS_DIGIT.copy()


_IS_ALNUM[65:91] = True


_IS_ALNUM[97:123] = True


_HEX_VALUE = np.full(256, -1, np.int64)


for _i, _c in enumerate("0123456789ABCDEF"):
    _HEX_VALUE[ord(_c)] = _i
    _HEX_VALUE[ord(_c.lower())] = _i


_IS_HEX = _HEX_VALUE >= 0


_LIT, _DIGIT, _SIGN, _ALNUM, _HEX = 0, 1, 2, 3, 4


def gill_checksum(body: str | bytes) -> int:
    """XOR checksum of a Gill message.

    Parameters
    ----------
    body : str or bytes
        The characters strictly between STX and ETX, e.g. ``"Q,229,002.74,M,00,"``.

    Returns
    -------
    int
        0-255; the sensor prints it as two upper-case hex digits after ETX.
    """
    data = body.encode("latin-1") if isinstance(body, str) else body
    value = 0
    for byte in data:
        value ^= byte
    return value


def nmea_checksum(body: str | bytes) -> int:
    """XOR checksum of an NMEA 0183 sentence.

    Parameters
    ----------
    body : str or bytes
        The characters strictly between ``$`` and ``*``, e.g. ``"IIMWV,120,R,002.10,M,A"``.

    Returns
    -------
    int
        0-255.
    """
    return gill_checksum(body)


def _xor_many(bodies: Sequence[str]) -> np.ndarray:
    """XOR checksum of many strings at once (``np.bitwise_xor.reduceat``)."""
    out = np.zeros(len(bodies), np.int64)
    if not bodies:
        return out
    lengths = np.fromiter((len(b) for b in bodies), np.int64, len(bodies))
    buf = np.frombuffer("".join(bodies).encode("latin-1"), np.uint8)
    nonempty = lengths > 0
    if buf.size:
        starts = np.concatenate(([0], np.cumsum(lengths)[:-1]))[nonempty]
        out[nonempty] = np.bitwise_xor.reduceat(buf, starts)
    return out


@dataclass(frozen=True)
class _PrefixStamp:
    """The chosen time stamp of a host prefix."""

    parts: tuple[int, int, int, int, int, int, int]
    spans: tuple[tuple[int, int], ...]  # Y, Mo, D, h, mi, s, f (f may be (-1, -1))
    digit_spans: tuple[tuple[int, int], ...]  # digits of every stamp in the prefix
    zone_h: float | None
    label: str
    count: int  # ISO stamps found in the prefix
    digits: int  # fractional digits of the chosen stamp


def _parse_prefix(prefix: str) -> _PrefixStamp | None:
    """Find the most precise ISO time stamp of a host prefix and its zone."""
    stamps = list(STAMP.finditer(prefix))
    if not stamps:
        return None
    best_index = max(range(len(stamps)), key=lambda i: (len(stamps[i].group("f") or ""), i))
    best = stamps[best_index]
    frac = best.group("f") or ""
    ns = int(frac.ljust(9, "0")) if frac else 0
    parts = (*(int(best.group(k)) for k in ("Y", "Mo", "D", "h", "mi", "s")), ns)
    spans = tuple(best.span(k) for k in ("Y", "Mo", "D", "h", "mi", "s", "f"))
    digit_spans = tuple(
        m.span(k) for m in stamps for k in ("Y", "Mo", "D", "h", "mi", "s", "f") if m.group(k)
    )
    zone: float | None = None
    if best.group("z"):
        zone = zone_hours(best.group("z"))
    else:
        token = ZONE_TOKEN.search(prefix)
        if token:
            zone = zone_hours(token.group(0))
    digits = len(frac)
    label = (
        f"host time stamp {best_index + 1} of {len(stamps)} in the line prefix "
        f"({digits} fractional digit{'s' if digits != 1 else ''})"
    )
    return _PrefixStamp(parts, spans, digit_spans, zone, label, len(stamps), digits)  # type: ignore[arg-type]


@dataclass
class MessageBlock:
    """Parsed message records (one entry per message line), before any decision."""

    line: np.ndarray  # int64, 1-based
    nmea: np.ndarray  # bool
    addr: np.ndarray  # <U1 ('' for NMEA)
    f1: np.ndarray  # float64: direction (polar/NMEA) or U
    f2: np.ndarray  # float64: speed or V
    f1_empty: np.ndarray
    f2_empty: np.ndarray
    signed: np.ndarray  # bool: a field carries a sign (UV mode)
    unit: np.ndarray  # <U1
    status: np.ndarray  # |S2 (ASCII bytes)
    has_cs: np.ndarray
    cs_ok: np.ndarray
    has_stamp: np.ndarray
    stamp_ok: np.ndarray
    stamp_ns: np.ndarray  # int64 local time
    zone_h: np.ndarray  # float64, NaN = no zone
    stamp_count: np.ndarray  # int64: ISO stamps in the prefix
    stamp_digits: np.ndarray  # int64: fractional digits of the chosen stamp
    stamp_label: str = ""  # how the time stamp was found, for the earliest stamped line
    label_line: int = 0  # that line

    @staticmethod
    def concat(blocks: Sequence[MessageBlock]) -> MessageBlock:
        """Join blocks and order the records by line number."""
        names = [
            f for f in MessageBlock.__dataclass_fields__ if f not in ("stamp_label", "label_line")
        ]
        joined = {n: np.concatenate([getattr(b, n) for b in blocks]) for n in names}
        labelled = [(b.label_line, b.stamp_label) for b in blocks if b.stamp_label]
        line, label = min(labelled) if labelled else (0, "")
        if not bool(np.all(np.diff(joined["line"]) > 0)):
            order = np.argsort(joined["line"], kind="stable")
            joined = {n: v[order] for n, v in joined.items()}
        return MessageBlock(**joined, stamp_label=label, label_line=line)

    @staticmethod
    def empty() -> MessageBlock:
        """A block with no record."""
        i, b, f = np.zeros(0, np.int64), np.zeros(0, bool), np.zeros(0, np.float64)
        u1, u2 = np.zeros(0, "<U1"), np.zeros(0, "S2")
        return MessageBlock(i, b, u1, f, f, b, b, b, u1, u2, b, b, b, b, i, f, i, i)


def _floats(values: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Float values of numeric strings (NaN for empty ones) and the empty mask."""
    empty = np.fromiter((v == "" for v in values), bool, len(values))
    out = np.array([float(v) if v else np.nan for v in values], dtype=np.float64)
    return out.reshape(len(values)), empty


def _general_records(lines: Sequence[str], numbers: np.ndarray) -> tuple[MessageBlock, list[int]]:
    """Parse lines with the general regular expression.

    Parameters
    ----------
    lines : sequence of str
        Lines without terminators.
    numbers : numpy.ndarray
        Their 1-based line numbers.

    Returns
    -------
    block : MessageBlock
        The lines holding a message.
    unmatched : list of int
        Indexes (into ``lines``) of the other lines.
    """
    if not lines:
        return MessageBlock.empty(), []
    found = _LINES.findall("\n".join(lines))
    if len(found) != len(lines):  # pragma: no cover - defensive: one result per line
        found = [_LINES.fullmatch(s).groups("") for s in lines]  # type: ignore[union-attr]
    g = _G
    is_msg = [bool(t[g["addr"]] or t[g["talker"]]) for t in found]
    unmatched = [i for i, ok in enumerate(is_msg) if not ok]
    rows = [t for t, ok in zip(found, is_msg, strict=True) if ok]
    if not rows:
        return MessageBlock.empty(), unmatched
    cols = list(zip(*rows, strict=True))

    def col(name: str) -> tuple[str, ...]:
        return cols[g[name]]

    nmea = np.array([bool(t) for t in col("talker")], bool)
    f1s = [a if n else b for a, b, n in zip(col("angle"), col("f1"), nmea, strict=True)]
    f2s = [a if n else b for a, b, n in zip(col("nspeed"), col("f2"), nmea, strict=True)]
    f1, f1_empty = _floats(f1s)
    f2, f2_empty = _floats(f2s)
    signed = np.array(
        [a.startswith(SIGNS) or b.startswith(SIGNS) for a, b in zip(f1s, f2s, strict=True)], bool
    )
    unit = np.where(nmea, np.array(col("nunit"), "<U1"), np.array(col("unit"), "<U1"))
    status = np.where(nmea, np.array(col("nstatus"), "S2"), np.array(col("status"), "S2"))
    bodies = [a if n else b for a, b, n in zip(col("nbody"), col("gbody"), nmea, strict=True)]
    css = [a if n else b for a, b, n in zip(col("ncs"), col("gcs"), nmea, strict=True)]
    has_cs = np.array([c != "" for c in css], bool)
    given = np.array([int(c, 16) if c else -1 for c in css], np.int64)
    cs_ok = ~has_cs | (_xor_many(bodies) == given)
    stamps = [_parse_prefix(p) for p in col("pre")]
    has_stamp = np.array([s is not None for s in stamps], bool)
    parts = np.array([s.parts if s else (1970, 1, 1, 0, 0, 0, 0) for s in stamps], np.int64)
    stamp_ns, stamp_ok = compose_ns(parts.T.reshape(7, len(stamps)))
    zone = np.array([s.zone_h if s and s.zone_h is not None else np.nan for s in stamps])
    count = np.array([s.count if s else 0 for s in stamps], np.int64)
    digits = np.array([s.digits if s else 0 for s in stamps], np.int64)
    sel = np.flatnonzero(np.asarray(is_msg))
    first = next((i for i, s in enumerate(stamps) if s is not None), None)
    label = stamps[first].label if first is not None else ""  # type: ignore[union-attr]
    label_line = int(numbers[sel[first]]) if first is not None else 0
    block = MessageBlock(
        line=numbers[sel].astype(np.int64),
        nmea=nmea,
        addr=np.array(col("addr"), "<U1"),
        f1=f1,
        f2=f2,
        f1_empty=f1_empty,
        f2_empty=f2_empty,
        signed=signed,
        unit=unit.astype("<U1"),
        status=status.astype("S2"),
        has_cs=has_cs,
        cs_ok=cs_ok,
        has_stamp=has_stamp,
        stamp_ok=stamp_ok & has_stamp,
        stamp_ns=stamp_ns,
        zone_h=zone.astype(np.float64),
        stamp_count=count,
        stamp_digits=digits,
        stamp_label=label,
        label_line=label_line,
    )
    return block, unmatched


def _horner(mat: np.ndarray, cols: Sequence[int]) -> np.ndarray:
    """Integer value of the decimal digits in columns ``cols`` of every row of ``mat``.

    Parameters
    ----------
    mat : numpy.ndarray
        n x width bytes; the columns hold ASCII digits (checked by the template).
    cols : sequence of int
        Digit columns, most significant first (at most 9).

    Returns
    -------
    numpy.ndarray of int32 or int64
    """
    dtype = np.int32 if len(cols) <= 8 else np.int64  # 57 * 11111111 < 2**31
    acc = mat[:, cols[0]].astype(dtype)
    for col in cols[1:]:
        acc *= 10
        acc += mat[:, col]
    acc -= dtype(48 * int("1" * len(cols)))
    return acc


@dataclass
class _Number:
    """Layout of one fixed-width numeric field of a template."""

    sign_col: int | None
    digit_cols: list[int]
    scale: float

    def decode(self, mat: np.ndarray) -> np.ndarray:
        """Values of the field in every row (same as ``float(text)``)."""
        value = _horner(mat, self.digit_cols) / self.scale
        if self.sign_col is not None:
            value = np.where(mat[:, self.sign_col] == ord("-"), -value, value)
        return value

    @staticmethod
    def of(text: str, start: int) -> _Number:
        """Layout of the numeric text ``text`` found at column ``start``."""
        sign = start if text.startswith(SIGNS) else None
        body = text[1:] if sign is not None else text
        offset = start + (1 if sign is not None else 0)
        int_part, _, dec_part = body.partition(".")
        cols = [offset + i for i in range(len(int_part))]
        cols += [offset + len(int_part) + 1 + i for i in range(len(dec_part))]
        return _Number(sign, cols, float(10 ** len(dec_part)))


def _word_masks(
    classes: np.ndarray, literal: np.ndarray, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """uint64 masks checking literal bytes and digit bytes of padded rows, 8 at a time.

    A row conforms when ``row & mask == value`` (literal bytes equal, digit bytes in
    0x30-0x3F) and ``((row & lo) + six) & hi == 0`` (digit low nibbles at most 9).
    """
    mask = np.zeros(width, np.uint8)
    value = np.zeros(width, np.uint8)
    lo = np.zeros(width, np.uint8)
    six = np.zeros(width, np.uint8)
    hi = np.zeros(width, np.uint8)
    n = classes.size
    is_lit = classes == _LIT
    is_dig = classes == _DIGIT
    mask[:n][is_lit], value[:n][is_lit] = 0xFF, literal[is_lit]
    mask[:n][is_dig], value[:n][is_dig] = 0xF0, 0x30
    lo[:n][is_dig], six[:n][is_dig], hi[:n][is_dig] = 0x0F, 0x06, 0xF0
    return tuple(a.view(np.uint64) for a in (mask, value, lo, six, hi))  # type: ignore[return-value]


@dataclass
class _Template:
    """A fixed line layout: byte classes per column and where each field is."""

    length: int
    width: int
    classes: np.ndarray
    literal: np.ndarray
    words: tuple[np.ndarray, ...]
    nmea: bool
    addr: str
    unit: str
    f1: _Number
    f2: _Number
    status_span: tuple[int, int]
    body_span: tuple[int, int]
    cs_span: tuple[int, int] | None
    stamp: _PrefixStamp | None
    signed: bool

    @staticmethod
    def from_line(line: str) -> _Template | None:
        """Build the template of ``line``, or None if it holds no fixed-width message."""
        m = _LINE.fullmatch(line)
        if m is None:
            return None
        nmea = bool(m.group("talker"))
        k1, k2, ks, kb, kc = (
            ("angle", "nspeed", "nstatus", "nbody", "ncs")
            if nmea
            else ("f1", "f2", "status", "gbody", "gcs")
        )
        if not m.group(k1) or not m.group(k2):
            return None
        classes = np.full(len(line), _LIT, np.int8)
        stamp = _parse_prefix(m.group("pre"))
        if stamp is not None:
            for a, b in stamp.digit_spans:
                classes[a:b] = _DIGIT
        for key in (k1, k2):
            a, b = m.span(key)
            for j in range(a, b):
                classes[j] = _SIGN if line[j] in SIGNS else _DIGIT if line[j].isdigit() else _LIT
        a, b = m.span(ks)
        classes[a:b] = _ALNUM
        cs_span = m.span(kc) if m.group(kc) else None
        if cs_span is not None:
            classes[cs_span[0] : cs_span[1]] = _HEX
        literal = np.frombuffer(line.encode("latin-1"), np.uint8).copy()
        width = -(-len(line) // 8) * 8
        return _Template(
            length=len(line),
            width=width,
            classes=classes,
            literal=literal,
            words=_word_masks(classes, literal, width),
            nmea=nmea,
            addr="" if nmea else m.group("addr"),
            unit=m.group("nunit" if nmea else "unit"),
            f1=_Number.of(m.group(k1), m.start(k1)),
            f2=_Number.of(m.group(k2), m.start(k2)),
            status_span=m.span(ks),
            body_span=m.span(kb),
            cs_span=cs_span,
            stamp=stamp,
            signed=m.group(k1).startswith(SIGNS) or m.group(k2).startswith(SIGNS),
        )

    def conforms(self, mat: np.ndarray) -> np.ndarray:
        """True for the rows of ``mat`` (n x width bytes, C order) that follow this layout."""
        words = mat.view(np.uint64)
        mask, value, lo, six, hi = self.words
        ok = np.ones(mat.shape[0], bool)
        for j in range(words.shape[1]):
            column = words[:, j]
            if mask[j]:
                ok &= (column & mask[j]) == value[j]
            if lo[j]:
                ok &= (((column & lo[j]) + six[j]) & hi[j]) == 0
        tables = {_SIGN: _IS_SIGN, _ALNUM: _IS_ALNUM, _HEX: _IS_HEX}
        for col in np.flatnonzero(np.isin(self.classes, list(tables))).tolist():
            ok &= tables[int(self.classes[col])][mat[:, col]]
        return ok

    def xor_of_body(self, mat: np.ndarray) -> np.ndarray:
        """XOR of the checksummed bytes of every row (8 bytes at a time, then folded)."""
        b0, b1 = self.body_span
        span = np.zeros(self.width, np.uint8)
        span[b0:b1] = 0xFF
        span64 = span.view(np.uint64)
        words = mat.view(np.uint64)
        acc = np.zeros(mat.shape[0], np.uint64)
        for j in np.flatnonzero(span64).tolist():
            acc ^= words[:, j] & span64[j]
        for shift in (32, 16, 8):
            acc ^= acc >> np.uint64(shift)
        return (acc & np.uint64(0xFF)).astype(np.int64)

    def extract(self, mat: np.ndarray, lines: np.ndarray) -> MessageBlock:
        """Decode conforming rows into records (same results as the general path)."""
        n = mat.shape[0]
        a, b = self.status_span
        status = np.ascontiguousarray(mat[:, a:b]).view(f"S{b - a}").ravel().astype("S2")
        if self.cs_span is not None:
            c0 = self.cs_span[0]
            given = _HEX_VALUE[mat[:, c0]] * 16 + _HEX_VALUE[mat[:, c0 + 1]]
            cs_ok = self.xor_of_body(mat) == given
        else:
            cs_ok = np.ones(n, bool)
        if self.stamp is not None:
            parts = []
            for j, (s0, s1) in enumerate(self.stamp.spans):
                if s0 < 0:
                    parts.append(np.zeros(n, np.int64))
                    continue
                value = _horner(mat, list(range(s0, s1)))
                parts.append(value * 10 ** (9 - (s1 - s0)) if j == 6 else value)
            stamp_ns, stamp_ok = compose_ns(parts)
            zone, label = self.stamp.zone_h, self.stamp.label
        else:
            stamp_ns, stamp_ok = np.zeros(n, np.int64), np.zeros(n, bool)
            zone, label = None, ""
        return MessageBlock(
            line=lines.astype(np.int64),
            nmea=np.full(n, self.nmea),
            addr=np.full(n, self.addr, "<U1"),
            f1=self.f1.decode(mat),
            f2=self.f2.decode(mat),
            f1_empty=np.zeros(n, bool),
            f2_empty=np.zeros(n, bool),
            signed=np.full(n, self.signed),
            unit=np.full(n, self.unit, "<U1"),
            status=status,
            has_cs=np.full(n, self.cs_span is not None),
            cs_ok=cs_ok,
            has_stamp=np.full(n, self.stamp is not None),
            stamp_ok=stamp_ok & (self.stamp is not None),
            stamp_ns=stamp_ns,
            zone_h=np.full(n, np.nan if zone is None else zone),
            stamp_count=np.full(n, self.stamp.count if self.stamp else 0, np.int64),
            stamp_digits=np.full(n, self.stamp.digits if self.stamp else 0, np.int64),
            stamp_label=label,
            label_line=int(lines[0]) if n else 0,
        )


def _gather_rows(padded: np.ndarray, starts: np.ndarray, length: int, width: int) -> np.ndarray:
    """Copy the lines starting at ``starts`` (sorted) into an n x width C-order array.

    Consecutive lines of one length sit ``length + 1`` bytes apart, so runs of them are
    copied as strided blocks; scattered lines fall back to fancy indexing.
    """
    n = starts.size
    breaks = np.flatnonzero(np.diff(starts) != length + 1) + 1
    if breaks.size > max(16, n // 64):
        return np.lib.stride_tricks.sliding_window_view(padded, width)[starts]
    out = np.empty((n, width), np.uint8)
    bounds = [0, *breaks.tolist(), n]
    for a, b in itertools.pairwise(bounds):
        block = np.lib.stride_tricks.as_strided(
            padded[int(starts[a]) :], shape=(b - a, width), strides=(length + 1, 1), writeable=False
        )
        out[a:b] = block
    return out


def _fast_records(
    data: bytes, starts: np.ndarray, lengths: np.ndarray
) -> tuple[list[MessageBlock], np.ndarray]:
    """Decode the lines of the frequent fixed layouts with numpy.

    Parameters
    ----------
    data : bytes
        The file content with LF line ends.
    starts, lengths : numpy.ndarray
        Offset and length of every line.

    Returns
    -------
    blocks : list of MessageBlock
    handled : numpy.ndarray of bool
        Lines decoded here (the others go to the general path).
    """
    handled = np.zeros(lengths.size, bool)
    blocks: list[MessageBlock] = []
    if lengths.size < MIN_TEMPLATE_LINES:
        return blocks, handled
    padded = np.frombuffer(data + bytes(8), np.uint8)
    per_length = np.bincount(lengths)
    values = np.flatnonzero(per_length >= MIN_TEMPLATE_LINES)
    used = misses = 0
    for length in values[np.argsort(-per_length[values], kind="stable")].tolist():
        if used >= _MAX_TEMPLATES or misses >= 8:
            break
        if length == 0:
            continue
        idx = np.flatnonzero(lengths == length)  # line indexes, ascending
        before = used
        for _attempt in range(3):
            remaining = idx[~handled[idx]]
            if remaining.size < MIN_TEMPLATE_LINES or used >= _MAX_TEMPLATES:
                break
            template = None
            for j in remaining[:16]:
                template = _Template.from_line(
                    data[starts[j] : starts[j] + length].decode("latin-1")
                )
                if template is not None:
                    break
            if template is None:
                break
            for i in range(0, remaining.size, _CHUNK_ROWS):  # cache-sized row blocks
                rows = remaining[i : i + _CHUNK_ROWS]
                mat = _gather_rows(padded, starts[rows], length, template.width)
                ok = template.conforms(mat)
                if ok.any():
                    blocks.append(template.extract(mat[ok], rows[ok] + 1))
                    handled[rows[ok]] = True
            used += 1
        misses = misses + 1 if used == before else 0
    return blocks, handled


@dataclass
class ParsedMessages:
    """Everything found in a message file."""

    records: MessageBlock
    n_lines: int
    skipped: dict[int, str]  # line number -> reason, for non-message lines
    slot_lines: np.ndarray  # bool per line: occupies a message slot (untimed clock)
    notes: list[str]


def _split_lines(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, bytes]:
    """Line starts and lengths (LF, CRLF or CR terminators)."""
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    buf = np.frombuffer(data, np.uint8)
    newlines = np.flatnonzero(buf == 10)
    starts = np.concatenate(([0], newlines + 1)).astype(np.int64)
    ends = np.concatenate((newlines, [buf.size])).astype(np.int64)
    if data.endswith(b"\n") or not data:
        starts, ends = starts[:-1], ends[:-1]
    return buf, starts, ends - starts, data


def _special_words(lines: Sequence[str]) -> dict[int, str]:
    """Index of each line holding a banner/configuration word -> its first such word."""
    joined = "\n".join(lines)
    starts = np.cumsum([0] + [len(t) + 1 for t in lines[:-1]]) if lines else np.zeros(0)
    words: dict[int, str] = {}
    for m in _SPECIAL.finditer(joined):
        words.setdefault(int(np.searchsorted(starts, m.start(), "right")) - 1, m.group(0).upper())
    return words


def _classify(lines: Sequence[str], numbers: Sequence[int], notes: list[str]) -> dict[int, str]:
    """Reasons for the lines that hold no message.

    A line naming ``WINDSONIC`` opens a banner block: it and the directly following
    non-message lines (at most 8, none with STX/ETX) are banner lines; lines with
    ``CHECKSUM``, ``ALIGNMENT``, ``*PASS*``/``*FAIL*`` ... are banner lines anywhere. Lines
    with STX or ETX are message fragments. A poll-command echo (``?``, ``Q``, ``!``, ``&``)
    or configuration dialogue (``CONFIGURATION MODE``, ``D3``, ``M2,U1,O1,...``) is
    recognised on lines without a host time stamp: after a host prefix a lone letter is a
    message fragment.
    """
    reasons: dict[int, str] = {}
    block_start: int | None = None
    previous = -2
    words = _special_words(lines)
    for i, (text, number) in enumerate(zip(lines, numbers, strict=True)):
        previous, last = number, previous
        if "\x02" in text or "\x03" in text:
            reasons[number] = "truncated or garbled line"
            block_start = None
            continue
        word = words.get(i, "")
        special = bool(word)
        if word == "WINDSONIC":
            block_start = number
        elif block_start is not None and (number != last + 1 or number - block_start > 8):
            block_start = None
        stripped = text.strip(_REST_STRIP)
        if not text.strip():
            reason = "blank line"
        elif word == "CONFIGURATION MODE" or _CONFIG.match(stripped):
            reason = "configuration-mode dialogue"
        elif block_start is not None or special:
            reason = "power-up banner line"
            if "*FAIL*" in text.upper():
                notes.append(
                    f"power-up banner reports a failed checksum (line {number}): "
                    "the sensor used its default settings"
                )
        elif len(stripped) <= 8 and _ECHO.match(stripped):
            reason = "poll command echo"
        else:
            reason = "truncated or garbled line"
        reasons[number] = reason
    return reasons


def parse_messages(data: bytes) -> ParsedMessages:
    """Find every message in a raw capture (fast fixed-layout path + general path)."""
    _buf, starts, lengths, data = _split_lines(data)
    blocks, handled = _fast_records(data, starts, lengths)
    rest_idx = np.flatnonzero(~handled)
    rest_lines = [
        data[s : s + n].decode("latin-1")
        for s, n in zip(starts[rest_idx].tolist(), lengths[rest_idx].tolist(), strict=True)
    ]
    general, unmatched = _general_records(rest_lines, rest_idx + 1)
    parts = [b for b in (*blocks, general) if b.line.size] or [general]
    records = parts[0] if len(parts) == 1 else MessageBlock.concat(parts)
    notes: list[str] = []
    numbers = [int(rest_idx[i]) + 1 for i in unmatched]
    skipped = _classify([rest_lines[i] for i in unmatched], numbers, notes)
    slot_lines = np.ones(lengths.size, bool)
    for number, reason in skipped.items():
        if reason != "truncated or garbled line":
            slot_lines[number - 1] = False
    banners = [n for n, r in skipped.items() if r == "power-up banner line"]
    if banners and records.line.size and records.line.min() < min(banners):
        notes.append(f"power-up banner after data (line {min(banners)}): the sensor restarted")
    return ParsedMessages(records, int(lengths.size), skipped, slot_lines, notes)
