"""Shared machinery of the fuzz tests: mutations, the per-case contract, statistics.

A *target* is one reader (MovingAI ``.map``, ``.scen``, ROS ``.yaml`` + image,
PNG/PGM image, ``.npy`` label array, SPICE netlist).  A *case* is a file made
by applying a short list of mutations to a seed (a real map or netlist, or a
small generated file) and writing it to a scratch folder.  Every case must be
answered by the contract the package documents:

* either a result that passes the target's checks (and equals an independent
  reference reading where one exists),
* or a resistgrid exception that is also a ValueError, whose message is one
  line, names the file and, for text formats, gives a line number inside the
  file (or is one of the whole-file errors listed by the target);
* no other exception, no warning outside the resistgrid hierarchy, no hang:
  a case that runs past :data:`HANG_SECONDS` is stopped and reported;
* on the command line (``resistgrid solve FILE``) exit status 0, or 2 with
  one ``resistgrid: error:`` line on stderr (the reader's message) and no
  traceback.

The same functions serve the CI-sized tests (``tests/test_fuzz_*.py``) and the
long run (``benchmarks/fuzz_long.py``).
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import re
import signal
import struct
import sys
import time
import traceback
import warnings
import zlib
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

import resistgrid as rg

#: A case still running after this many seconds is a hang (a generous bound: the
#: cases take milliseconds; the maximum is measured and reported, not asserted).
HANG_SECONDS = 5.0

#: Memory this harness pretends the machine has while fuzzing, so that a declared
#: size between this and the real memory is refused too and no case allocates much.
FUZZ_MEMORY = 1 << 30

_LINE = re.compile(r"\bline (\d+)\b")

#: What a reference reading returns for a file the reader must refuse.
INVALID = "invalid"


# -- mutations ------------------------------------------------------------------------
TOKENS: tuple[bytes, ...] = (
    b"\x00", b"\xff", b"\xfe\xff", b"\xef\xbb\xbf", b"\x0c", b"\x0b", b"\x1c", b"\x85",
    "\u2028".encode(), b"\r", b"\n", b"\r\n", b"\t", b" ", b"#", b";", b"*", b"+", b"$",
    b":", b"[", b"{", b"&a ", b"*a", b"!!python/object/apply:os.system ['true']",
    b"\xc3\x28", b"\xed\xa0\x80", b"nan", b"inf", b"-1", b"0", b"9" * 40, b"." * 5000,
    b"@" * 50, b"\n\n\n", b"%", b"\"", b"'", b"\\",
)

NUMBERS: tuple[str, ...] = (
    "0", "-0", "1", "-1", "2", "3", "nan", "NaN", "inf", "-inf", "+inf", "1e999", "-1e999",
    "1e-400", "1e308", "4.9e-324", "1e-320", "99999999999999999999999999999", "1000000000",
    "2147483648", "4294967296", "65536", "65535", "256", "255", "0x10", "1_000", "", " ",
    "1.5", ".5", "5.", "1e", "e5", "--1", "\u0661\u0662", "\uff11", "1e1000000",
)

WORDS: tuple[str, ...] = (
    "map", "type", "octile", "height", "width", "version", "image:", "resolution:",
    "origin:", "negate:", "mode:", "trinary", "scale", "raw", "occupied_thresh:",
    "free_thresh:", "R1", "V1", "I1", "C1", "X1", ".end", ".subckt", ".include", ".control",
    ".endc", ".op", ".title", "+", "0", "gnd", "dc", "1k", "4.7meg", "10u", "{x}", "P5", "P2",
    "P6", "255", "\x00", "'<f8'", "'|b1'", "'<c16'", "'|O'", "'<U3'", "'V8'", "'<M8[s]'",
    "True", "False", "()", "(0,)", "(-1, 2)", "(99999999999, 99999999999)", "'>i4'",
)

_FRAC = st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 0.01), st.sampled_from([0.0, 1.0]))
_INDEX = st.integers(0, 10**6)


def mutation() -> st.SearchStrategy:
    """One mutation: a tuple (name, *parameters) understood by :func:`mutate`."""
    return st.one_of(
        st.tuples(st.just("truncate"), _FRAC),
        st.tuples(st.just("flip"), _FRAC, st.integers(0, 7)),
        st.tuples(st.just("noise"), _FRAC, st.integers(1, 64), st.integers(0, 2**32 - 1)),
        st.tuples(st.just("insert"), _FRAC, st.sampled_from(TOKENS)),
        st.tuples(st.just("delete"), _FRAC, st.integers(1, 64)),
        st.tuples(st.just("dup"), _FRAC, st.integers(1, 256)),
        st.tuples(st.just("number"), _INDEX, st.sampled_from(NUMBERS)),
        st.tuples(st.just("word"), _INDEX, st.sampled_from(WORDS)),
        st.tuples(st.just("line_del"), _INDEX),
        st.tuples(st.just("line_dup"), _INDEX),
        st.tuples(st.just("line_swap"), _INDEX, _INDEX),
        st.tuples(st.just("eol"), st.sampled_from([b"\r\n", b"\r", b"\n\r", b"\n\n"])),
        st.tuples(st.just("case"), _FRAC, st.integers(1, 64)),
    )


_MUTATIONS: dict[int, st.SearchStrategy] = {}


def mutations(max_size: int = 4) -> st.SearchStrategy:
    """One to ``max_size`` mutations (the strategy is built once and kept)."""
    if max_size not in _MUTATIONS:
        _MUTATIONS[max_size] = st.lists(mutation(), min_size=1, max_size=max_size)
    return _MUTATIONS[max_size]


_NUM_RE = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_WORD_RE = re.compile(rb"[^\s]+")


def _at(data: bytes, frac: float) -> int:
    return min(len(data), int(frac * len(data)))


def mutate(data: bytes, ops: Sequence[tuple]) -> bytes:
    """Apply the mutations ``ops`` to ``data``, deterministically."""
    for op in ops:
        name = op[0]
        if name == "truncate":
            data = data[: _at(data, op[1])]
        elif name == "flip" and data:
            i = min(_at(data, op[1]), len(data) - 1)
            data = data[:i] + bytes([data[i] ^ (1 << op[2])]) + data[i + 1 :]
        elif name == "noise":
            i = _at(data, op[1])
            noise = np.random.default_rng(op[3]).integers(0, 256, op[2], dtype=np.uint8)
            data = data[:i] + noise.tobytes() + data[i + op[2] :]
        elif name == "insert":
            i = _at(data, op[1])
            data = data[:i] + op[2] + data[i:]
        elif name == "delete":
            i = _at(data, op[1])
            data = data[:i] + data[i + op[2] :]
        elif name == "dup":
            i = _at(data, op[1])
            data = data[:i] + data[i : i + op[2]] + data[i:]
        elif name in ("number", "word"):
            rx = _NUM_RE if name == "number" else _WORD_RE
            spans = [m.span() for m in rx.finditer(data, 0, min(len(data), 1 << 16))]
            if spans:
                a, b = spans[op[1] % len(spans)]
                data = data[:a] + op[2].encode("utf-8") + data[b:]
        elif name.startswith("line_"):
            lines = data.split(b"\n")
            k = op[1] % len(lines)
            if name == "line_del":
                del lines[k]
            elif name == "line_dup":
                lines.insert(k, lines[k])
            else:
                j = op[2] % len(lines)
                lines[k], lines[j] = lines[j], lines[k]
            data = b"\n".join(lines)
        elif name == "eol":
            data = data.replace(b"\r\n", b"\n").replace(b"\n", op[1])
        elif name == "case":
            i = _at(data, op[1])
            data = data[:i] + data[i : i + op[2]].swapcase() + data[i + op[2] :]
    return data


def fix_png_crcs(data: bytes) -> bytes:
    """Recompute the CRC of every complete chunk of a (mutated) PNG, so that the
    decoder gets past its checksum test and sees the mutated content."""
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return data
    out = bytearray(data[:8])
    i = 8
    while i + 8 <= len(data):
        (n,) = struct.unpack(">I", data[i : i + 4])
        end = i + 12 + n
        if end > len(data):
            out += data[i:]
            return bytes(out)
        kind_body = data[i + 4 : i + 8 + n]
        out += data[i : i + 8 + n] + struct.pack(">I", zlib.crc32(kind_body) & 0xFFFFFFFF)
        i = end
    out += data[i:]
    return bytes(out)


def png_bytes(width: int, height: int, *, bit_depth: int = 8, colour: int = 0,
              pixels: bytes | None = None) -> bytes:
    """A PNG with the given header; ``pixels`` is the raw (unfiltered) image data."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, colour, 0, 0, 0)
    idat = zlib.compress(pixels if pixels is not None else b"")
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


# -- running one case -----------------------------------------------------------------
class Hang(BaseException):
    """Raised in a case that runs past the hang bound (a BaseException, so that no
    reader's ``except Exception`` can turn it into an ordinary error)."""


@contextlib.contextmanager
def hang_guard(seconds: float = HANG_SECONDS):
    if not hasattr(signal, "setitimer"):  # pragma: no cover - not POSIX
        yield
        return

    def on_alarm(signum, frame):
        raise Hang(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    t0 = time.monotonic()
    outer = signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        if outer[0] > 0:  # give back the rest of an outer timer (pytest-timeout's)
            left = max(outer[0] - (time.monotonic() - t0), 1e-3)
            signal.setitimer(signal.ITIMER_REAL, left, outer[1])


@contextlib.contextmanager
def small_machine(memory: int = FUZZ_MEMORY):
    """Make resistgrid believe the machine has ``memory`` bytes available."""
    import resistgrid._validation as v

    real = v.available_memory
    v.available_memory = lambda: memory
    try:
        yield
    finally:
        v.available_memory = real


@dataclass
class Outcome:
    accepted: bool
    error: str | None = None        # exception class name when rejected
    message: str | None = None
    seconds: float = 0.0
    failure: str | None = None      # a broken contract, with the details
    case: str = ""                  # what the case was (for the slowest-case report)
    data: bytes = field(default=b"", repr=False)

    def check(self) -> None:
        if self.failure:
            raise AssertionError(self.failure)


@dataclass
class Target:
    """One reader under fuzz.

    ``read(path)`` returns the result; ``validate(result, path, data)`` raises
    AssertionError for a wrong one; ``reference(path, data)`` returns an
    independent expected result, or None when it abstains; ``compare(result,
    expected)`` raises for a mismatch.  ``whole_file`` lists patterns of text-format
    messages that rightly name no line.
    """

    name: str
    suffix: str
    read: Callable
    text: bool
    validate: Callable | None = None
    reference: Callable | None = None
    compare: Callable | None = None
    cli: bool = True
    whole_file: tuple[str, ...] = ()
    write: Callable | None = None   # write(folder, data) -> path, for multi-file formats
    post: Callable | None = None    # post-processing of mutated bytes (e.g. PNG CRCs)
    #: Bugs reported to the reader's owner and tolerated here until fixed: pairs of
    #: (regex on the broken contract, regex on the message).  Each has its own
    #: strict-xfail regression test; remove the entry with the fix.
    known: tuple[tuple[str, str], ...] = ()


def _describe(data: bytes) -> str:
    head = data[:300]
    return f"{len(data)} bytes, starting {head!r}"


def _no_address(text: str) -> str:
    """A message with object addresses (``at 0x7f...``) blanked out."""
    return re.sub(r"0x[0-9a-fA-F]{6,}", "0x?", text)


def _cli_check(path: Path, api_message: str | None, workdir: Path) -> str | None:
    """Run ``resistgrid solve PATH``; return a failure description or None."""
    from resistgrid.cli import main

    out = workdir / "phi.npy"
    err, std = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std), \
                warnings.catch_warnings(), hang_guard(), small_machine():
            warnings.simplefilter("ignore")
            rc = main(["solve", str(path), "--method", "direct", "--out", str(out)])
    except SystemExit as exc:
        return f"the CLI raised SystemExit({exc.code}); stderr {err.getvalue()!r}"
    except Hang:
        raise
    except BaseException as exc:
        return f"the CLI let {type(exc).__name__} out: {exc}\n{traceback.format_exc()}"
    text = err.getvalue()
    lines = [ln for ln in text.splitlines() if not ln.startswith("resistgrid: warning:")]
    if "Traceback" in text:
        return f"the CLI printed a traceback: {text}"
    if rc == 0:
        if api_message is not None:
            return f"the CLI accepted a file the API refused ({api_message})"
        return None
    if rc != 2:
        return f"the CLI exited with {rc}; stderr {text!r}"
    if len(lines) != 1 or not lines[0].startswith("resistgrid: error: "):
        return f"the CLI's stderr is not one error line: {text!r}"
    if api_message is not None and _no_address(lines[0]) != _no_address(
            f"resistgrid: error: {api_message}"):
        return f"the CLI's message {lines[0]!r} is not the reader's {api_message!r}"
    if out.exists():
        return "the CLI failed but wrote its output"
    return None


def run_case(target: Target, data: bytes, workdir: Path, *, cli: bool = False,
             expect_line: int | None = None) -> Outcome:
    """Write ``data`` as a file of ``target`` in ``workdir``, read it, check the contract.

    ``expect_line``: a case built to be bad at a known line; the error must say so.
    """
    if target.post is not None:
        data = target.post(data)
    for p in workdir.iterdir():  # what the previous case left (seed images stay)
        if p.name.startswith(("case", "phi", ".phi")):
            p.unlink()
    path = target.write(workdir, data) if target.write else workdir / f"case{target.suffix}"
    if not target.write:
        path.write_bytes(data)
    what = f"{target.name} case: {_describe(data)}"
    out = _judge(target, data, path, workdir, what, cli, expect_line)
    out.case, out.data = what, data
    return out


def _judge(target, data, path, workdir, what, cli, expect_line) -> Outcome:
    t0 = time.perf_counter()
    result = exc = None
    tb = ""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with hang_guard(), small_machine():
                result = target.read(path)
        except Hang as h:
            return Outcome(False, "Hang", str(h), time.perf_counter() - t0,
                           failure=f"{what}: hang: {h}\n{traceback.format_exc()}")
        except Exception as e:  # judged below
            exc = e
            tb = traceback.format_exc()
    seconds = time.perf_counter() - t0
    foreign = [w for w in caught if not issubclass(w.category, rg.ResistGridWarning)]
    if foreign:
        w = foreign[0]
        return Outcome(exc is None, None, None, seconds, failure=(
            f"{what}: a {w.category.__name__} leaked out of the reader: {w.message} "
            f"({w.filename}:{w.lineno})"))
    if exc is not None:
        name = type(exc).__name__
        msg = str(exc)
        fail = None
        if not (isinstance(exc, rg.ResistGridError) and isinstance(exc, ValueError)):
            fail = f"{name} is not a resistgrid ValueError:\n{tb}"
        elif "\n" in msg or len(msg) > 1000:
            fail = f"the message is not one short line ({len(msg)} chars): {msg[:300]!r}"
        elif str(path) not in msg:
            fail = f"the message does not name the file {path}: {msg!r}"
        elif target.text:
            m = _LINE.search(msg)
            n_lines = max(data.count(b"\n"), len(data.splitlines())) + 1
            if m is None:
                if not any(re.search(p, msg) for p in target.whole_file):
                    fail = f"the message gives no line number: {msg!r}"
            elif not 1 <= int(m.group(1)) <= n_lines + 1:
                fail = f"line {m.group(1)} is outside the file ({n_lines} lines): {msg!r}"
            if fail is None and expect_line is not None and (
                    m is None or int(m.group(1)) != expect_line):
                fail = f"the error should name line {expect_line}: {msg!r}"
        if fail is None and target.reference is not None:
            try:
                expected = target.reference(path, data)
            except Exception:  # an abstaining reference
                expected = None
            if expected is not None and not (isinstance(expected, str) and expected == INVALID):
                fail = f"a valid file was refused ({msg!r})"
        if fail is None and cli and target.cli:
            fail = _cli_check(path, msg, workdir)
        if fail is not None and any(re.search(f, fail) and re.search(m, msg)
                                    for f, m in target.known):
            return Outcome(False, f"{name} (known bug)", msg, seconds)
        return Outcome(False, name, msg, seconds,
                       failure=None if fail is None else f"{what}: {fail}")
    fail = None
    if expect_line is not None:
        fail = f"a file bad at line {expect_line} was accepted"
    try:
        if fail is None and target.validate is not None:
            target.validate(result, path, data)
        if fail is None and target.reference is not None:
            expected = target.reference(path, data)
            if isinstance(expected, str) and expected == INVALID:
                fail = "an invalid file was accepted"
            elif expected is not None:
                target.compare(result, expected)
    except AssertionError as e:
        fail = f"wrong result: {e}"
    if fail is None and cli and target.cli:
        fail = _cli_check(path, None, workdir)
    return Outcome(True, None, None, seconds, failure=None if fail is None else f"{what}: {fail}")


# -- statistics ---------------------------------------------------------------------
@dataclass
class Stats:
    name: str
    cases: int = 0
    accepted: int = 0
    errors: Counter = field(default_factory=Counter)
    failures: list = field(default_factory=list)
    times: list = field(default_factory=list)
    slowest: tuple = (0.0, "", b"")

    def add(self, o: Outcome) -> None:
        self.cases += 1
        self.accepted += o.accepted
        if o.error:
            self.errors[o.error] += 1
        self.times.append(o.seconds)
        if o.seconds > self.slowest[0]:
            self.slowest = (o.seconds, o.case, o.data)
        if o.failure:
            self.failures.append(o.failure)

    def line(self) -> str:
        t = np.array(self.times or [0.0])
        errs = ", ".join(f"{k} {v}" for k, v in self.errors.most_common())
        return (f"{self.name:10s} {self.cases:6d} cases  {self.accepted:6d} accepted  "
                f"{len(self.failures):4d} failures  max {t.max() * 1e3:7.1f} ms  "
                f"mean {t.mean() * 1e3:6.2f} ms  p99 {np.percentile(t, 99) * 1e3:7.1f} ms  "
                f"[{errs}]")


STATS: dict[str, Stats] = {}


def record(o: Outcome, name: str) -> Outcome:
    STATS.setdefault(name, Stats(name)).add(o)
    return o


def stderr_report() -> None:  # pragma: no cover - a summary on request
    for s in STATS.values():
        print(s.line(), file=sys.stderr)


if os.environ.get("RESISTGRID_FUZZ_REPORT"):  # pragma: no cover
    # ``RESISTGRID_FUZZ_REPORT=1 pytest tests/test_fuzz_*.py`` prints the per-reader
    # case counts and times of the CI-sized run when the session ends
    atexit.register(stderr_report)


# =====================================================================================
# the targets
# =====================================================================================
def _check_grid_2d(result, path, data) -> None:
    assert isinstance(result, rg.Grid), f"returned {type(result).__name__}, not a Grid"
    assert result.ndim == 2 and result.labels.dtype == np.int8
    assert set(np.unique(result.labels).tolist()) <= {rg.FREE, rg.OBSTACLE}


def _same_labels(result, expected) -> None:
    assert result.labels.shape == expected.shape, (result.labels.shape, expected.shape)
    bad = np.argwhere(result.labels != expected)
    assert bad.size == 0, f"{len(bad)} labels differ, first at {tuple(bad[0])}"


# -- MovingAI .map ----------------------------------------------------------------
_MAI_CODES = {ord("."): 0, ord("G"): 0, ord("S"): 0, ord("@"): 1, ord("O"): 1, ord("T"): 1,
              ord("W"): 1}


def reference_movingai(path, data: bytes):
    """A strict reading of the canonical layout; None (abstain) for anything else."""
    lines = [ln[:-1] if ln.endswith(b"\r") else ln for ln in data.split(b"\n")]
    if len(lines) < 4 or lines[0] != b"type octile" or lines[3] != b"map":
        return None
    m_h = re.fullmatch(rb"height ([0-9]{1,9})", lines[1])
    m_w = re.fullmatch(rb"width ([0-9]{1,9})", lines[2])
    if not (m_h and m_w):
        return None
    h, w = int(m_h.group(1)), int(m_w.group(1))
    if h == 0 or w == 0 or 2 * h * w > 0.8 * FUZZ_MEMORY:
        return None
    body = lines[4:]
    while body and body[-1] == b"":
        body.pop()
    if len(body) != h or any(len(r) != w for r in body):
        return None
    lut = np.full(256, -1, np.int8)
    for c, v in _MAI_CODES.items():
        lut[c] = v
    labels = lut[np.frombuffer(b"".join(body), np.uint8)].reshape(h, w)
    return None if (labels < 0).any() else labels


def movingai_text(labels: np.ndarray, rng: np.random.Generator) -> bytes:
    """A canonical .map file of a 0/1 label array (random terrain characters)."""
    chars = np.where(labels == 0, rng.choice(list(b".GS"), labels.shape),
                     rng.choice(list(b"@OTW"), labels.shape)).astype(np.uint8)
    rows = b"\n".join(r.tobytes() for r in chars)
    h, w = labels.shape
    return b"type octile\nheight %d\nwidth %d\nmap\n%s\n" % (h, w, rows)


MOVINGAI = Target(
    name="movingai", suffix=".map", read=lambda p: rg.load_map(p), text=True,
    validate=_check_grid_2d, reference=reference_movingai, compare=_same_labels,
    whole_file=(r"needs an estimated .* GiB",),
)


def movingai_seeds(maps_dir: Path) -> list[bytes]:
    seeds = [p.read_bytes() for p in sorted((maps_dir / "movingai").glob("*.map"))]
    rng = np.random.default_rng(1)
    for shape in ((1, 1), (1, 7), (5, 3), (16, 16)):
        seeds.append(movingai_text((rng.random(shape) < 0.3).astype(np.int8), rng))
    return seeds


# -- MovingAI .scen ------------------------------------------------------------------
_SCEN_ROW = re.compile(r"([0-9]+)\t([^\t]+)\t([0-9]+)\t([0-9]+)\t([0-9]+)\t([0-9]+)\t"
                       r"([0-9]+)\t([0-9]+)\t([0-9]+(?:\.[0-9]+)?)")


def reference_scenarios(path, data: bytes):
    """A strict reading of tab-separated ``version 1`` files; None to abstain."""
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        return None
    if re.search(r"[^\t\n\r\x20-\x7e]", text):
        return None
    lines = [ln[:-1] if ln.endswith("\r") else ln for ln in text.split("\n")]
    if not lines or lines[0] not in ("version 1", "version 1.0"):
        return None
    out = []
    for no, ln in enumerate(lines[1:], start=2):
        if ln == "":
            continue
        m = _SCEN_ROW.fullmatch(ln)
        if m is None or m.group(2) != m.group(2).strip():
            return None
        b, name, w, h, sx, sy, gx, gy = (m.group(1), m.group(2), *map(int, m.groups()[2:8]))
        if len(m.group(1)) > 30 or any(len(g) > 30 for g in m.groups()[2:8]):
            return None
        if w == 0 or h == 0 or sx >= w or gx >= w or sy >= h or gy >= h:
            return None
        out.append((int(b), name, w, h, (sx, sy), (gx, gy), float(m.group(9)), no))
    return out


def _check_scenarios(result, path, data) -> None:
    assert isinstance(result, list)
    n_lines = data.count(b"\n") + 1
    for s in result:
        assert isinstance(s, rg.io.Scenario)
        assert s.map_width > 0 and s.map_height > 0
        assert 0 <= s.start_xy[0] < s.map_width and 0 <= s.start_xy[1] < s.map_height
        assert 0 <= s.goal_xy[0] < s.map_width and 0 <= s.goal_xy[1] < s.map_height
        assert np.isfinite(s.optimal_length) and s.optimal_length >= 0
        assert s.start == (s.start_xy[1], s.start_xy[0])
        assert 1 <= s.line <= n_lines


def _same_scenarios(result, expected) -> None:
    got = [(s.bucket, s.map_name, s.map_width, s.map_height, tuple(s.start_xy),
            tuple(s.goal_xy), s.optimal_length, s.line) for s in result]
    assert got == expected, next((g, e) for g, e in zip(got + [None] * len(expected),
                                                        expected + [None] * len(got)) if g != e)


SCEN = Target(
    name="scen", suffix=".scen", read=lambda p: rg.load_scenarios(p), text=True,
    validate=_check_scenarios, reference=reference_scenarios, compare=_same_scenarios,
    cli=False, whole_file=(r"needs an estimated .* GiB",),
)


def scen_seeds(maps_dir: Path) -> list[bytes]:
    seeds = [p.read_bytes() for p in sorted((maps_dir / "movingai").glob("*.scen"))]
    seeds.append(b"version 1\n0\tm.map\t3\t2\t0\t1\t2\t0\t2.41421356\n")
    seeds.append(b"version 1\r\n\r\n1\tdir/a b.map\t10\t10\t9\t9\t0\t0\t12.7279\r\n")
    return seeds


# -- images (PGM, PNG) and the map_server rule ----------------------------------------
def _expected_occupancy(grey: np.ndarray, alpha, n_colour: int, white: float = 255.0, *,
                        mode="trinary", negate=False, occupied=0.65, free=0.196) -> np.ndarray:
    """map_server's pixel rule, written out again: 1 occupied, 0 free, -1 unknown.
    ``white`` is the grey level of white (255, 65535, a Netpbm maxval); the
    occupancy is (white - v) / white, one division, as documented by load_map."""
    if mode == "trinary" and alpha is not None:
        grey = (grey * n_colour + alpha) / (n_colour + 1)  # alpha only with 8-bit colour
    v = white - grey if negate else grey
    if mode == "raw":
        v = v * (255.0 / white) if white != 255.0 else v
        p, known = v / 100.0, v <= 100.0
    else:
        p = (white - v) / white
        known = np.ones(v.shape, bool) if (mode != "scale" or alpha is None) else alpha >= 255
    occ = np.full(v.shape, -1, np.int8)
    occ[known & (p < free)] = 0
    occ[known & (p > occupied)] = 1
    return occ


def _decode_for_reference(path: Path):
    """(grey, alpha, n_colour, white) of the plain image modes, or None to abstain."""
    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Image.open(path) as im:
            im.load()
            mode = im.mode
            arr = np.asarray(im)
    if mode == "1":
        return arr.astype(np.float64) * 255.0, None, 1, 255.0
    if mode == "L":
        return arr.astype(np.float64), None, 1, 255.0
    if mode == "RGB":
        return arr.astype(np.float64).mean(axis=-1), None, 3, 255.0
    if mode in ("LA", "RGBA"):
        c = arr[..., :-1].astype(np.float64)
        return c.mean(axis=-1), arr[..., -1].astype(np.float64), c.shape[-1], 255.0
    if mode in ("I;16", "I;16B", "I;16L"):
        return arr.astype(np.float64), None, 1, 65535.0
    return None


_SEP = rb"(?:[ \t\r\n]|#[^\r\n]*[\r\n])+"  # a comment runs to the end of its line
_NETPBM_HEADER = re.compile(rb"P([2356])" + (_SEP + rb"([0-9]{1,9})") * 3 + rb"[ \t\r\n]")


def reference_netpbm(data: bytes):
    """(grey, None, n_colour, maxval) of a PGM/PPM by the Netpbm format's own definition
    (grey in samples, maxval white); :data:`INVALID` for a raster too short or a sample
    above maxval; None (abstain) for anything unusual (form feeds or a comment right
    after the maxval, comments in a plain raster, zero sizes, huge sizes)."""
    m = _NETPBM_HEADER.match(data)
    if m is None:
        return None
    kind = int(m.group(1))
    w, h, maxval = (int(g) for g in m.groups()[1:])
    if w == 0 or h == 0 or w * h > FUZZ_MEMORY // 64:
        return None
    if not 1 <= maxval <= 65535:
        return INVALID
    channels = 3 if kind in (3, 6) else 1
    n = w * h * channels
    rest = data[m.end():]
    if kind in (2, 3):
        if b"#" in rest:
            return None
        tokens = rest.split()[:n]
        if len(tokens) < n or not all(t.isdigit() for t in tokens):
            return INVALID
        if any(len(t) > 10 for t in tokens):
            return None
        samples = np.array([int(t) for t in tokens], dtype=np.float64)
    else:
        size = 1 if maxval < 256 else 2
        if len(rest) < n * size:
            return INVALID
        fmt = f">{n}{'B' if size == 1 else 'H'}"
        samples = np.array(struct.unpack(fmt, rest[: n * size]), dtype=np.float64)
    if (samples > maxval).any():
        return INVALID
    grey = samples.reshape(h, w, channels).mean(axis=-1)
    return grey, None, channels, float(maxval)


def reference_image(path, data: bytes):
    if data[:1] == b"P" and data[1:2] in b"2356" and data[1:2]:
        dec = reference_netpbm(data)
        if dec is None or isinstance(dec, str):
            return dec
        return np.where(_expected_occupancy(*dec) == 0, 0, 1).astype(np.int8)
    dec = _decode_for_reference(path)
    if dec is None or dec[0].ndim != 2 or dec[0].size == 0:
        return None
    occ = _expected_occupancy(*dec)
    return np.where(occ == 0, 0, 1).astype(np.int8)


_IMAGE_WHOLE_FILE = (r"not a readable image", r"too many to read safely",
                     r"needs an estimated .* GiB", r"floating-point images",
                     r"image has unexpected shape", r"integer image values")

PGM = Target(name="pgm", suffix=".pgm", read=lambda p: rg.load_map(p), text=False,
             validate=_check_grid_2d, reference=reference_image, compare=_same_labels)
PNG = Target(name="png", suffix=".png", read=lambda p: rg.load_map(p), text=False,
             validate=_check_grid_2d, reference=reference_image, compare=_same_labels,
             post=fix_png_crcs)


def _pil_bytes(arr: np.ndarray, mode: str, fmt: str) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(arr).convert(mode).save(buf, format=fmt)
    return buf.getvalue()


def image_seeds(maps_dir: Path, fmt: str) -> list[bytes]:
    """Real ROS images (PGM) or small PNGs made from them in several colour modes."""
    pgms = sorted((maps_dir / "ros").glob("*/*.pgm"))
    if fmt == "PPM":
        seeds = [p.read_bytes() for p in pgms]
        seeds += [b"P5\n3 2\n255\n" + bytes([254, 0, 205, 254, 254, 0]),
                  b"P2\n# a comment\n3 2\n255\n254 0 205\n254 254 0\n",
                  b"P5\n2 2\n65535\n" + bytes(8), b"P4\n8 2\n\x0f\xf0"]
        return seeds
    from PIL import Image

    seeds = []
    for k, p in enumerate(pgms):
        with Image.open(p) as im:
            arr = np.asarray(im.convert("L"))[:48, :64]
        mode = ("L", "LA", "RGB", "RGBA", "P", "1")[k % 6]
        seeds.append(_pil_bytes(arr, mode, "PNG"))
    seeds.append(png_bytes(3, 2, pixels=b"\x00" + bytes([254, 0, 205]) + b"\x00" + bytes(3)))
    return seeds


# -- ROS map_server yaml + image -----------------------------------------------------------
ROS_IMAGES: dict[str, Path] = {}


def ros_seeds(maps_dir: Path) -> list[bytes]:
    seeds = []
    for y in sorted((maps_dir / "ros").glob("*/*.yaml")):
        seeds.append(y.read_bytes())
        for img in y.parent.glob("*.pgm"):
            ROS_IMAGES[img.name] = img
    seeds.append(b"image: lse_arena.pgm\nmode: raw\nresolution: 0.05\norigin: [1, 2]\n"
                 b"negate: 1\noccupied_thresh: 0.9\nfree_thresh: 0.1\n")
    seeds.append(b"image: map.pgm\nmode: scale\nresolution: 1\norigin: [-1.5, 2.0, 0.5]\n"
                 b"negate: false\noccupied_thresh: 0.5\nfree_thresh: 0.5\nextra: {a: [1, 2]}\n")
    return seeds


def prepare_ros_folder(folder: Path) -> None:
    """Link the real ROS images into the scratch folder under their own names."""
    for name, src in ROS_IMAGES.items():
        dst = folder / name
        if not dst.exists():
            dst.symlink_to(src)


def _write_yaml(folder: Path, data: bytes) -> Path:
    p = folder / "case.yaml"
    p.write_bytes(data)
    return p


def reference_ros(path: Path, data: bytes):
    """map_server's reading of a plain yaml (numbers as numbers, lower-case mode, an
    8-bit grey image next to it); None to abstain."""
    import yaml

    try:
        text = data.decode("utf-8")
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except Exception:
        return None
    if not isinstance(doc, dict) or not isinstance(node, yaml.MappingNode):
        return None
    keys = [k.value for k, _ in node.value if isinstance(k, yaml.ScalarNode)]
    if len(keys) != len(set(keys)) or len(keys) != len(node.value):
        return None
    if any("\ufeff" in k for k in keys):  # a second byte-order mark: YAML keeps it in
        return None                        # the key, the reader strips it; abstain

    def num(v):
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            return False
        try:
            return np.isfinite(float(v))
        except OverflowError:
            return False

    req = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")
    if any(k not in doc for k in req) or not isinstance(doc["image"], str):
        return None
    res, occ_t, free_t = doc["resolution"], doc["occupied_thresh"], doc["free_thresh"]
    origin = doc["origin"]
    if not (num(res) and res > 0 and num(occ_t) and num(free_t)):
        return None
    if not (0 <= occ_t <= 1 and 0 <= free_t <= 1 and free_t <= occ_t):
        return None
    if not (isinstance(origin, list) and len(origin) in (2, 3) and all(map(num, origin))):
        return None
    negate = doc.get("negate", 0)
    if negate not in (0, 1) or not isinstance(negate, (int, bool)):
        return None
    mode = doc.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        return None
    name = doc["image"]
    if name.strip() != name or not re.fullmatch(r"[\w.-]+\.pgm", name):
        return None
    img = path.parent / name
    if not img.is_file():
        return None
    dec = _decode_for_reference(img)
    if dec is None or dec[1] is not None or dec[2] != 1:
        return None
    occ = _expected_occupancy(dec[0], None, 1, dec[3], mode=mode, negate=bool(negate),
                              occupied=occ_t, free=free_t)
    labels = np.where(occ == 0, 0, 1).astype(np.int8)
    o = tuple(float(v) for v in origin) + ((0.0,) if len(origin) == 2 else ())
    return labels, float(res), o


def _check_ros(result, path, data) -> None:
    _check_grid_2d(result, path, data)
    assert result.resolution is not None and np.isfinite(result.resolution)
    assert result.resolution > 0
    assert len(result.origin) == 3 and np.isfinite(result.origin).all()


def _same_ros(result, expected) -> None:
    labels, res, origin = expected
    _same_labels(result, labels)
    assert result.resolution == res, (result.resolution, res)
    assert tuple(result.origin) == origin, (result.origin, origin)


ROS = Target(
    name="ros", suffix=".yaml", read=lambda p: rg.load_map(p), text=True,
    validate=_check_ros, reference=reference_ros, compare=_same_ros, write=_write_yaml,
    whole_file=(r"missing required key", r"far too large", r"needs an estimated .* GiB",
                r"free_thresh \(.*\) must not exceed", r"\(the image named on line"),
)


# -- .npy label arrays (load_map, as the CLI reads them, and Grid) -----------------
def reference_npy(path, data: bytes):
    """np.load's array if it is a valid label array by the documented rules,
    :data:`INVALID` if the reader must refuse it, or None to abstain."""
    try:
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception:
        return None
    if not isinstance(arr, np.ndarray):
        return None
    if arr.ndim == 0 or arr.size == 0:
        return INVALID
    k = arr.dtype.kind
    if k == "b":
        return arr.astype(np.int8)
    if k == "f":
        with np.errstate(all="ignore"):
            ok = np.isfinite(arr).all() and (arr == np.round(arr)).all()
        if not ok:
            return INVALID
    elif k not in "iu":
        return INVALID
    if ((arr < 0) | (arr > 3)).any():
        return INVALID
    return arr.astype(np.int8)


def _read_npy_both(path: Path):
    """The CLI's reader, load_map; and Grid() on np.load's array must agree with it."""
    grid = rg.load_map(str(path))
    with warnings.catch_warnings():
        # numpy's own note on a header it had to parse the Python 2 way (a line break
        # inside it, say): the oracle's, not the reader's, which keeps it in
        warnings.simplefilter("ignore", UserWarning)
        arr = np.load(path, allow_pickle=False)
    direct = rg.Grid(arr)
    assert np.array_equal(direct.labels, grid.labels), "load_map and Grid(np.load) differ"
    return grid


def _check_npy(result, path, data) -> None:
    assert isinstance(result, rg.Grid) and result.labels.dtype == np.int8
    assert set(np.unique(result.labels).tolist()) <= {0, 1, 2, 3}


NPY = Target(name="npy", suffix=".npy", read=_read_npy_both, text=False,
             validate=_check_npy, reference=reference_npy, compare=_same_labels)


def npy_bytes(arr: np.ndarray, **kw) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False, **kw)
    return buf.getvalue()


def npy_seeds(maps_dir: Path | None) -> list[bytes]:
    rng = np.random.default_rng(3)
    lab = rng.integers(0, 4, (6, 7))
    seeds = [npy_bytes(lab.astype(t)) for t in ("i1", "u1", ">i4", "<i8", "u2", "f4", "f8")]
    seeds += [npy_bytes(lab.astype(bool)), npy_bytes(np.asfortranarray(lab)),
              npy_bytes(rng.integers(0, 4, (3, 4, 5)).astype(np.int8)),
              npy_bytes(np.array([2, 0, 0, 3], np.int16)), npy_bytes(np.zeros((0, 3))),
              npy_bytes(np.array(2)), npy_bytes(lab.astype("c8")), npy_bytes(lab.astype("U1"))]
    if maps_dir is not None:
        for name in ("arena.map", "maze-32-32-2.map", "room-32-32-4.map"):
            g = rg.load_map(maps_dir / "movingai" / name)
            labels = g.labels[:40, :40].copy()
            labels[tuple(np.argwhere(labels == 0)[0])] = rg.GOAL
            seeds.append(npy_bytes(labels))
    return seeds


# -- SPICE netlists -------------------------------------------------------------------
def _read_and_solve_netlist(path: Path):
    net = rg.spice.read_netlist(path)
    return net, net.solve()


def _check_netlist(result, path, data) -> None:
    """The solution satisfies Kirchhoff's laws for the elements as parsed."""
    net, volts = result
    assert set(volts) == set(net.nodes[1:])
    v = np.array([0.0] + [volts[n] for n in net.nodes[1:]])
    assert np.isfinite(v).all()
    index = {n.lower(): k for k, n in enumerate(net.nodes)}
    index.update({"0": 0, "gnd": 0})
    kcl = np.zeros(len(v))
    scale = np.zeros(len(v))
    a, b = net.resistor_nodes[:, 0], net.resistor_nodes[:, 1]
    i_r = (v[a] - v[b]) / net.resistance
    np.add.at(kcl, a, i_r)
    np.add.at(kcl, b, -i_r)
    np.add.at(scale, a, np.abs(i_r))
    np.add.at(scale, b, np.abs(i_r))
    currents = net.source_currents()
    # currents near float64's limit (a 1e308 A source) overflow the sums: the scale is
    # then inf and KCL cannot be judged there, which the bound below lets pass
    with np.errstate(over="ignore", invalid="ignore"):
        for s in net.sources:
            p, m = index[s.plus.lower()], index[s.minus.lower()]
            i = s.value if s.kind == "I" else currents[s.name]
            kcl[p] += i
            kcl[m] -= i
            scale[p] += abs(i)
            scale[m] += abs(i)
            if s.kind == "V":
                assert abs(v[p] - v[m] - s.value) <= 1e-9 * max(abs(s.value), np.abs(v).max(),
                                                                1e-300)
        worst = np.abs(kcl[1:]) - 1e-8 * (scale[1:] + 1e-300) - 1e-12 * np.abs(v).max() * float(
            (1 / net.resistance).max(initial=0.0))
    worst = np.where(np.isinf(scale[1:]), -1.0, worst)
    assert (worst <= 0).all(), f"KCL fails at node {net.nodes[1 + int(np.argmax(worst))]}"


NETLIST = Target(
    name="netlist", suffix=".cir", read=_read_and_solve_netlist, text=True,
    validate=_check_netlist, cli=False,
    whole_file=(r"no DC path to ground", r"circuit matrix is singular",
                r"non-finite voltages"),
)


def netlist_seeds(root: Path) -> list[bytes]:
    seeds = [p.read_bytes() for p in sorted((root / "netlists").glob("*.cir"))]
    seeds += [p.read_bytes() for p in sorted((root / "tests" / "data" / "spice").glob("*.cir"))]
    seeds.append(b"divider\nV1 in 0 DC 4\nR1 in mid 1k\nR2 mid 0 3k ; comment\n+\n.op\n.end\n")
    seeds.append(b"* ladder\nI1 0 a 1m\nRa a b 10\nRb b 0 10\nRc a 0 1meg\n.end\n")
    return seeds


def random_circuit(rng: np.random.Generator, n_nodes: int, n_res: int):
    """A connected random resistor network with voltage and current sources: the
    netlist text and its node voltages by an independent dense nodal analysis."""
    names = ["0"] + [f"n{k}" for k in range(1, n_nodes)]
    edges = [(k, int(rng.integers(0, k))) for k in range(1, n_nodes)]  # a spanning tree
    edges += [tuple(int(x) for x in rng.integers(0, n_nodes, 2)) for _ in range(n_res)]
    edges = [(i, j) for i, j in edges if i != j]
    r = np.exp(rng.uniform(np.log(1.0), np.log(1e6), len(edges)))
    G = np.zeros((n_nodes, n_nodes))
    for (i, j), rr in zip(edges, r):
        G[i, i] += 1 / rr
        G[j, j] += 1 / rr
        G[i, j] -= 1 / rr
        G[j, i] -= 1 / rr
    n_v = int(rng.integers(1, max(2, n_nodes // 3)))
    vnodes = rng.choice(np.arange(1, n_nodes), size=min(n_v, n_nodes - 1), replace=False)
    vvals = rng.normal(0, 5, len(vnodes)).round(6)
    inodes = rng.integers(0, n_nodes, (int(rng.integers(0, 3)), 2))
    ivals = rng.normal(0, 1e-3, len(inodes)).round(9)
    J = np.zeros(n_nodes)
    for (p, m), val in zip(inodes, ivals):
        J[p] -= val
        J[m] += val
    fixed = np.zeros(n_nodes, bool)
    fixed[0] = True
    fixed[vnodes] = True
    vfix = np.zeros(n_nodes)
    vfix[vnodes] = vvals
    free = ~fixed
    v = vfix.copy()
    v[free] = np.linalg.solve(G[np.ix_(free, free)], J[free] - G[np.ix_(free, fixed)] @ vfix[fixed])
    lines = ["random network"]
    lines += [f"R{k} {names[i]} {names[j]} {float(rr)!r}"
              for k, ((i, j), rr) in enumerate(zip(edges, r))]
    lines += [f"V{k} {names[n]} 0 DC {float(val)!r}"
              for k, (n, val) in enumerate(zip(vnodes, vvals))]
    lines += [f"I{k} {names[p]} {names[m]} {float(val)!r}"
              for k, ((p, m), val) in enumerate(zip(inodes, ivals))]
    lines += [".op", ".end"]
    return "\n".join(lines) + "\n", dict(zip(names[1:], v[1:].tolist()))


TARGETS = {t.name: t for t in (MOVINGAI, SCEN, PGM, PNG, ROS, NPY, NETLIST)}


# =====================================================================================
# helpers of the test files
# =====================================================================================
#: Cases per reader in the CI-sized run of the test suite.
CI_CASES = 500

CORPUS = Path(__file__).resolve().parent / "data" / "fuzz"


def draw_and_run(data, target: Target, seeds: Sequence[bytes], workdir: Path, *,
                 cli_every: int = 10) -> Outcome:
    """One hypothesis-drawn case: a seed, a few mutations, and (1 in ``cli_every``)
    the command line too."""
    k = data.draw(st.integers(0, len(seeds) - 1), label="seed")
    ops = data.draw(mutations(), label="mutations")
    cli = data.draw(st.integers(0, cli_every - 1), label="cli") == cli_every // 2
    o = record(run_case(target, mutate(seeds[k], ops), workdir, cli=cli), target.name)
    o.check()
    return o


def garbage(templates: Sequence[bytes]) -> st.SearchStrategy:
    """Generated garbage: random bytes, or a template of the format whose ``{}``
    holes are filled with hostile numbers and words."""
    fill = st.one_of(st.sampled_from(NUMBERS), st.sampled_from(WORDS),
                     st.integers(-(2**70), 2**70).map(str),
                     st.text(max_size=12).map(lambda s: s.replace("{", "").replace("}", "")))

    @st.composite
    def from_template(draw):
        t = draw(st.sampled_from(list(templates))).decode("latin-1")
        holes = t.count("{}")
        vals = [draw(fill) for _ in range(holes)]
        return t.format(*vals).encode("utf-8", "surrogatepass")

    return st.one_of(st.binary(max_size=3000), from_template())


def corpus(reader: str, xfail: dict[str, str] | None = None) -> list:
    """The committed regression files of one reader (``tests/data/fuzz/<reader>/``) as
    pytest parameters; ``xfail`` maps a file name to the reason it still fails."""
    import pytest

    folder = CORPUS / reader
    files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
    xfail = xfail or {}
    return [pytest.param(p, id=p.name, marks=[pytest.mark.xfail(strict=True,
                                                                reason=xfail[p.name])]
                         if p.name in xfail else []) for p in files]


def crop_pgm(src: Path, size: int = 160) -> bytes:
    """A ``size`` x ``size`` window of a real PGM map, as a binary PGM with a comment."""
    from PIL import Image

    with Image.open(src) as im:
        arr = np.asarray(im.convert("L"))
    r0, c0 = arr.shape[0] // 3, arr.shape[1] // 3
    win = arr[r0 : r0 + size, c0 : c0 + size]
    h, w = win.shape
    return b"P5\n# cropped from %s\n%d %d\n255\n" % (src.name.encode(), w, h) + win.tobytes()
