#!/usr/bin/env python3
"""Fuzz driver for the config loader, ``vehstab.config.parse_config``.

Run by hand (see README.md in this folder); pytest does not collect it (it is not named
``test_*.py`` and defines no tests).

The contract under test (vehstab/config/__init__.py): whatever the input, ``parse_config``
returns a ``VehicleConfig`` or raises ``vehstab.errors.ConfigError``, and
``ConfigError.format()`` is one line.  Anything else -- another exception, a Python
warning (printed on stderr next to the error; off with ``--allow-warnings``), a multi-line
message, or a "valid" config that breaks a documented rule (a non-finite number, a
semiaxis out of range, a duplicate name, spin about a horizontal axis with cg_offset != 0)
-- is a crash: the driver prints it with a reproducer and exits 1.

Two engines:

* ``atheris`` (coverage-guided libFuzzer), used when ``import atheris`` works.  It is given
  a YAML-aware custom mutator, so that half of the mutations are structural (token swaps,
  line duplication, quoted keys with escapes, ...), the other half libFuzzer's byte-level
  ones.  libFuzzer options (``-runs=N``, ``-max_total_time=S``, ``-seed=S``, corpus dirs)
  pass through.
* ``mutate`` (no dependencies): a seeded mutational loop over the same seeds with the same
  mutators plus byte flips, insertions, deletions and splices.  ``--engine mutate`` forces it.

Both accept ``-runs=N`` or ``--runs N``.  ``--keep-going`` records every distinct crash
signature instead of stopping at the first, and exits 1 at the end if there was any.
Reproducers are written to ``--crash-dir`` (default ``$TMPDIR/vehstab-fuzz-crashes/``).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import random
import re
import sys
import tempfile
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SEED_DIRS = (ROOT / "configs", HERE / "corpus")
SOURCE = "fuzz.yaml"

# ----------------------------------------------------------------------------- the oracle


class ContractViolation(Exception):
    """parse_config returned or raised something the contract does not allow."""


def _imports():
    """The modules under test (imported late so atheris can instrument them)."""
    import vehstab.config as config
    from vehstab.errors import ConfigError

    return config, ConfigError


config = ConfigError = None  # bound in main()


def _finite(x: object) -> bool:
    return isinstance(x, float) and math.isfinite(x)


def check_config(cfg: object) -> None:
    """The documented rules hold for an accepted config (docs/configuration.md)."""
    if not isinstance(cfg, config.VehicleConfig):
        raise ContractViolation(f"parse_config returned {type(cfg).__name__}, not a VehicleConfig")
    v = cfg.vehicle
    semi = tuple(v.semiaxes)
    if len(semi) != 3 or not all(_finite(a) and 1e-6 <= a <= 1e6 for a in semi):
        raise ContractViolation(f"accepted semiaxes outside [1e-6, 1e6] m or not finite floats: {semi!r}")
    if not (_finite(v.fluid_density) and 1e-3 <= v.fluid_density <= 1e5):
        raise ContractViolation(f"accepted fluid_density {v.fluid_density!r}")
    if not (_finite(v.gravity) and 1e-6 <= v.gravity <= 1e3):
        raise ContractViolation(f"accepted gravity {v.gravity!r}")
    if not _finite(v.cg_offset):
        raise ContractViolation(f"accepted cg_offset {v.cg_offset!r}")
    if v.mass is not None and not (_finite(v.mass) and abs(v.mass - cfg.displaced_mass) <= 0.02 * cfg.displaced_mass * (1 + 1e-12)):
        raise ContractViolation(f"accepted mass {v.mass!r}, displaced {cfg.displaced_mass!r}")
    if v.inertia is not None:
        i = tuple(v.inertia)
        if len(i) != 3 or not all(_finite(x) and x > 0 for x in i):
            raise ContractViolation(f"accepted inertia {i!r}")
    if not cfg.motions:
        raise ContractViolation("accepted a config with no motions")
    names = [m.name for m in cfg.motions]
    if len(set(names)) != len(names) or not all(isinstance(n, str) and n.strip() for n in names):
        raise ContractViolation(f"accepted motion names {names!r}")
    for m in cfg.motions:
        if getattr(m, "family", None) == "axial":
            if m.axis not in (0, 1, 2) or not _finite(m.speed) or not _finite(m.spin):
                raise ContractViolation(f"accepted axial motion {m!r}")
            if v.cg_offset != 0 and m.axis != 2 and m.spin != 0:
                raise ContractViolation(f"accepted spin about a horizontal axis with cg_offset != 0: {m!r}")
        for key, value in vars(m).items() if hasattr(m, "__dict__") else ():
            values = value if isinstance(value, tuple) else (value,)
            for x in values:
                if isinstance(x, float) and not math.isfinite(x):
                    raise ContractViolation(f"accepted a non-finite {key} in {m!r}")


def check_error(err: BaseException) -> None:
    text = err.format()
    if not isinstance(text, str) or not text:
        raise ContractViolation(f"ConfigError.format() returned {text!r}")
    if len(text.splitlines()) != 1 or "\n" in text or "\r" in text:
        raise ContractViolation(f"ConfigError.format() is not one line: {text!r}")
    if not err.message or "expected" not in err.message:
        raise ContractViolation(f"ConfigError message does not say what is expected: {text!r}")


def one_input(data: bytes) -> None:
    """Run the oracle on one input; raises (anything) on a contract violation."""
    try:
        cfg = config.parse_config(data, SOURCE)
    except ConfigError as err:
        check_error(err)
    else:
        check_config(cfg)


# ----------------------------------------------------------------------------- mutators

TOKENS = [
    ".nan", ".NaN", ".inf", "-.inf", "+.inf", "1e999", "-1e999", "1e308", "4.9e-324", "-0", "0", "0.0",
    "-1", "1e-30", "1e30", "1e-6", "1e6", "1e-12", "-1e-15", "1e15", "1_000", "1__0", "010", "00", "0x10",
    "0o10", "0b1", "1:30", "1.5:2", "+1", "1.", ".5", "1e3", "1E3", "1e+3", "1.0e-3", "yes", "no", "on", "off",
    "y", "n", "true", "false", "True", "~", "null", "Null", "''", '""', "[]", "{}", "[1, 2]", "[1, 2, 3, 4]",
    "[.nan, 1, 1]", "[1, 1, .inf]", "[[1], 2, 3]", "[1, {a: 1}, 3]", "{a: 1}", "&a [1, *a]", "*missing",
    "&x 1", "*x", "!!binary AAAA", "!!python/object/apply:os.system ['true']", "!!float 1", "!!str 1",
    "!!int 1", "!!set {a}", "!!omap [a: 1]", "!custom 1", "2001-12-14", "2001-13-45", "b1", "b2", "b3", "b4",
    "B1", "b1 ", "neutral", "uniform", "axial", "oblique", "state", "b1b3", "b2b3", "upright", "inverted",
    "|\n  x", ">\n  x", "'", '"', "- x", "? x", "%YAML 1.1", "---", "...", '"\\u2028"', '"a\\nb"', '"\\x85"',
    '"\\0"', '"\\t"', "'a\nb'", "9" * 400, "1" + "0" * 5000, "é", "\u2028", "\x85", "\t", "#", "a: b", "@", "`",
    "<<: {semiaxes: [1, 1, 1]}", "=", "[1, 1, 1]", "[0.8, 0.095, 0.095]", "[1e-3, 1e-3, 1e-3]",
]
KEYS = ["name", "fluid_density", "gravity", "semiaxes", "mass", "cg_offset", "inertia", "equilibria",
        "family", "axis", "speed", "spin", "plane", "angle_deg", "branch", "omega", "velocity", "Pi", "P",
        "gravity_direction", "refine", "fixed", "semiaxis", "Semiaxes", "cg-offset", "spinn", "<<",
        '"semi\\naxes"', '"a\\u2028b"', '"\\x85"', '"na.me"', '"a[0]"', "? [a]", "? {a: 1}", "1", "null", "~",
        "''", "'sp in'", '"é"']
_VALUE = re.compile(rb"^(?P<head>\s*(?:- )?[^:#\n]*:[ \t]*)(?P<value>[^\n#]*)", re.M)
_KEY = re.compile(rb"^(?P<indent>\s*(?:- )?)(?P<key>[A-Za-z_][\w-]*)(?=:)", re.M)
_NUMBER = re.compile(rb"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])")


def _tok(rng: random.Random, pool: list[str]) -> bytes:
    return rng.choice(pool).encode("utf-8")


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True) or [b""]


def mut_value(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    spans = list(_VALUE.finditer(data))
    if not spans:
        return data + b"\nsemiaxes: " + _tok(rng, TOKENS) + b"\n"
    m = rng.choice(spans)
    return data[:m.start("value")] + _tok(rng, TOKENS) + data[m.end("value"):]


def mut_key(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    spans = list(_KEY.finditer(data))
    if not spans:
        return _tok(rng, KEYS) + b": 1\n" + data
    m = rng.choice(spans)
    return data[:m.start("key")] + _tok(rng, KEYS) + data[m.end("key"):]


def mut_number(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    spans = list(_NUMBER.finditer(data))
    if not spans:
        return mut_value(data, rng, seeds)
    m = rng.choice(spans)
    text = m.group().decode()
    try:
        x = float(text)
    except ValueError:
        x = 1.0
    choice = rng.randrange(6)
    if choice == 0:
        new = repr(-x)
    elif choice == 1:
        mantissa = f"{x:.17g}"                     # text, so exponents beyond float range survive
        new = f"{mantissa}e{rng.randint(-330, 330)}" if "e" not in mantissa else mantissa
    elif choice == 2:
        new = repr(x * (1 + rng.choice([1e-15, -1e-15, 1e-9, 0.019, 0.021, -0.021])))
    elif choice == 3:
        new = rng.choice(["0", "-0", "0" + text, text + "0", text + "_0", "1" + "0" * rng.randint(1, 400)])
    elif choice == 4:
        new = rng.choice([".nan", ".inf", "-.inf", "abc", "yes", "~", "[]"])
    else:
        new = text.replace(rng.choice("0123456789.-e") or "1", rng.choice("0123456789.-e_:"), 1)
    return data[:m.start()] + new.encode() + data[m.end():]


def mut_line(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    op = rng.randrange(6)
    if op == 0 and len(lines) > 1:
        del lines[i]
    elif op == 1:
        lines.insert(i, lines[i])
    elif op == 2:
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == 3:
        lines[i] = rng.choice([b" ", b"  ", b"\t", b"- ", b"? "]) + lines[i]
    elif op == 4:
        lines[i] = lines[i].lstrip(b" ")
    else:
        other = _lines(rng.choice(seeds))
        lines.insert(i, rng.choice(other))
    return b"".join(lines)


def mut_structure(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    op = rng.randrange(7)
    if op == 0:
        return b"- " + data.replace(b"\n", b"\n  ")                       # top level becomes a list
    if op == 1:
        return data + b"\n---\n" + rng.choice(seeds)                     # two documents
    if op == 2:
        return b"base: &b\n" + data.replace(b"\n", b"\n  ") + b"\n<<: *b\n"
    if op == 3:
        return data[: rng.randrange(len(data) + 1)]                     # truncation
    if op == 4:
        return b"{" + b", ".join(l.strip() for l in _lines(data) if l.strip() and not l.startswith(b"#")) + b"}"
    if op == 5:
        return rng.choice([b"\xef\xbb\xbf", b"%YAML 1.2\n---\n", b"--- !!map\n", b"# c\n", b"\t"]) + data
    return data.replace(b"\n", rng.choice([b"\r\n", b"\r", b"\n\n", b"\x85", b"\xe2\x80\xa8"]))


def mut_bytes(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(4)
        pos = rng.randrange(len(buf) + 1)
        if op == 0 and buf:
            buf[min(pos, len(buf) - 1)] ^= 1 << rng.randrange(8)
        elif op == 1:
            buf[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 2 and buf:
            del buf[pos:pos + rng.randint(1, 16)]
        else:
            buf[pos:pos] = rng.choice([b"\x00", b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x1b[31m", b"\x7f",
                                       b"\xe2\x80\xa8", b"\xc2\x85", b"\t", b"\r", b":", b"-", b"[", b"{",
                                       b"&", b"*", b"!", b"'", b'"', b"\\", b"%", b"@"])
    return bytes(buf)


def mut_splice(data: bytes, rng: random.Random, seeds: list[bytes]) -> bytes:
    other = rng.choice(seeds)
    a, b = rng.randrange(len(data) + 1), rng.randrange(len(other) + 1)
    return data[:a] + other[b:]


YAML_MUTATORS = (mut_value, mut_value, mut_key, mut_number, mut_number, mut_line, mut_line, mut_structure)
ALL_MUTATORS = YAML_MUTATORS + (mut_bytes, mut_bytes, mut_splice)


def mutate(data: bytes, rng: random.Random, seeds: list[bytes], mutators=ALL_MUTATORS) -> bytes:
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3, 5))):
        data = rng.choice(mutators)(data, rng, seeds)
    return data


# ----------------------------------------------------------------------------- crash handling


class Crashes:
    def __init__(self, crash_dir: Path, keep_going: bool) -> None:
        self.crash_dir, self.keep_going = crash_dir, keep_going
        self.signatures: dict[str, int] = {}

    @staticmethod
    def signature(exc: BaseException) -> str:
        frames = traceback.extract_tb(exc.__traceback__)
        where = next((f"{Path(f.filename).name}:{f.lineno}" for f in reversed(frames)
                      if "vehstab" in f.filename), "?")
        if isinstance(exc, ContractViolation):
            # One signature per kind of violation, not per message text.
            return f"ContractViolation:{re.sub(r'[:(].*', '', str(exc))[:60]}"
        return f"{type(exc).__name__}@{where}"

    def record(self, data: bytes, exc: BaseException) -> None:
        sig = self.signature(exc)
        first = sig not in self.signatures
        self.signatures[sig] = self.signatures.get(sig, 0) + 1
        if not first:
            return
        self.crash_dir.mkdir(parents=True, exist_ok=True)
        path = self.crash_dir / f"crash-{hashlib.sha1(data).hexdigest()[:16]}.yaml"
        path.write_bytes(data)
        print(f"\n=== CRASH [{sig}] ===\n{type(exc).__name__}: {exc}", file=sys.stderr)
        if not isinstance(exc, ContractViolation):
            traceback.print_exception(exc, file=sys.stderr)
        print(f"reproducer ({len(data)} bytes) written to {path}:\n{data!r}\n"
              f"replay: python tests/fuzz/fuzz_config.py --replay {path}", file=sys.stderr)
        if not self.keep_going:
            sys.stderr.flush()
            os._exit(1)

    def summary(self, n: int, seconds: float, engine: str) -> str:
        lines = [f"fuzz_config: {n:,} inputs in {seconds:.1f} s ({n / max(seconds, 1e-9):,.0f}/s, {engine}): "
                 f"{len(self.signatures)} distinct crash(es)"]
        lines += [f"  {count:>8,}  {sig}" for sig, count in sorted(self.signatures.items())]
        return "\n".join(lines)


def run_one(data: bytes, crashes: Crashes) -> None:
    try:
        one_input(data)
    except Exception as exc:  # noqa: BLE001 - every other outcome is a crash
        crashes.record(data, exc)
    except RecursionError as exc:  # pragma: no cover - RecursionError is an Exception; kept for clarity
        crashes.record(data, exc)


def load_seeds() -> list[bytes]:
    seeds = []
    for folder in SEED_DIRS:
        if folder.is_dir():
            seeds += [p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file() and not p.name.startswith(".")]
    return seeds or [b"semiaxes: [1, 1, 1]\n"]


# ----------------------------------------------------------------------------- engines


def run_mutate(runs: int, seed: int, max_time: float, crashes: Crashes) -> int:
    rng = random.Random(seed)
    seeds = load_seeds()
    pool = list(seeds)
    t0 = time.perf_counter()
    n = 0
    for data in seeds:                      # the seeds themselves first
        run_one(data, crashes)
        n += 1
    while n < runs and time.perf_counter() - t0 < max_time:
        parent = rng.choice(pool) if rng.random() < 0.3 else rng.choice(seeds)
        child = mutate(parent, rng, seeds)
        if len(child) > 200_000:
            child = child[:200_000]
        run_one(child, crashes)
        n += 1
        if rng.random() < 0.01 and len(pool) < 2000:   # keep a few mutants to mutate further
            pool.append(child)
        if n % 20_000 == 0:
            print(f"  ... {n:,} inputs, {time.perf_counter() - t0:.0f} s, {len(crashes.signatures)} crash(es)",
                  file=sys.stderr)
    print(crashes.summary(n, time.perf_counter() - t0, f"mutate, seed {seed}"), file=sys.stderr)
    return 1 if crashes.signatures else 0


def run_atheris(atheris, argv: list[str], runs: int | None, crashes: Crashes, seed: int) -> int:
    seeds = load_seeds()
    state = {"n": 0, "t0": time.perf_counter()}

    def report_and_exit() -> None:
        print(crashes.summary(state["n"], time.perf_counter() - state["t0"], "atheris/libFuzzer"), file=sys.stderr)
        sys.stderr.flush()
        sys.stdout.flush()
        os._exit(1 if crashes.signatures else 0)

    def test_one_input(data: bytes) -> None:
        state["n"] += 1
        run_one(data, crashes)
        if state["n"] % 20_000 == 0:
            print(f"  ... {state['n']:,} inputs, {time.perf_counter() - state['t0']:.0f} s, "
                  f"{len(crashes.signatures)} crash(es)", file=sys.stderr)
        if runs is not None and state["n"] >= runs:
            report_and_exit()

    mrng = random.Random(seed)

    def custom_mutator(data: bytes, max_size: int, mseed: int) -> bytes:
        mrng.seed(mseed)
        if not data or mrng.random() < 0.15:
            data = mrng.choice(seeds)
        if mrng.random() < 0.5:
            out = mutate(data, mrng, seeds, YAML_MUTATORS)
        else:
            out = atheris.Mutate(data, max_size)
        return out[:max_size]

    atheris.Setup(argv, test_one_input, custom_mutator=custom_mutator)
    atheris.Fuzz()
    report_and_exit()     # reached only if libFuzzer returns
    return 0


# ----------------------------------------------------------------------------- main


def parse_args(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=None, help="number of inputs (also accepted as -runs=N)")
    p.add_argument("--engine", choices=("auto", "atheris", "mutate"), default="auto")
    p.add_argument("--seed", type=int, default=1, help="RNG seed of the mutate engine and the custom mutator")
    p.add_argument("--max-time", type=float, default=float("inf"), help="mutate engine: stop after S seconds")
    p.add_argument("--keep-going", action="store_true", help="record distinct crashes and continue")
    p.add_argument("--crash-dir", type=Path, default=Path(tempfile.gettempdir()) / "vehstab-fuzz-crashes")
    p.add_argument("--replay", type=Path, nargs="+", help="run these files once and report")
    p.add_argument("--allow-warnings", action="store_true",
                   help="do not treat Python warnings (e.g. numpy RuntimeWarning) as crashes")
    args, rest = p.parse_known_args(argv)
    passthrough = []
    for a in rest:
        m = re.fullmatch(r"-runs=(\d+)", a)
        if m:
            args.runs = int(m.group(1))
        else:
            passthrough.append(a)
    return args, passthrough


def main(argv: list[str] | None = None) -> int:
    global config, ConfigError
    argv = list(sys.argv if argv is None else argv)
    args, passthrough = parse_args(argv[1:])
    crashes = Crashes(args.crash_dir, args.keep_going)
    if not args.allow_warnings:
        # A warning is printed on stderr next to the one-line error: it breaks the contract
        # just as a second line in the message would, so it counts as a crash.
        import warnings

        warnings.simplefilter("error")
    atheris = None
    if args.engine in ("auto", "atheris") and not args.replay:
        try:
            import atheris  # type: ignore[no-redef]
        except ImportError:
            if args.engine == "atheris":
                print("fuzz_config: atheris is not installed (pip install atheris)", file=sys.stderr)
                return 2
            atheris = None
    if atheris is not None:
        import numpy  # noqa: F401 - imported before instrumentation: only the loader is instrumented
        import vehstab.physics.equilibria  # noqa: F401
        import vehstab.physics.vehicle  # noqa: F401

        with atheris.instrument_imports(include=["yaml", "vehstab.config", "vehstab.errors"]):
            config, ConfigError = _imports()
    else:
        config, ConfigError = _imports()
    if args.replay:
        crashes.keep_going = True
        for path in args.replay:
            before = len(crashes.signatures)
            run_one(path.read_bytes(), crashes)
            print(f"{path}: {'CRASH' if len(crashes.signatures) > before else 'ok'}", file=sys.stderr)
        return 1 if crashes.signatures else 0
    if atheris is not None:
        lib_args = [argv[0], *passthrough]
        if args.runs is not None:
            lib_args.append(f"-runs={args.runs}")
        if not any(a.startswith("-seed=") for a in lib_args):
            lib_args.append(f"-seed={args.seed}")
        if not any(not a.startswith("-") for a in passthrough):
            # libFuzzer writes new inputs into its first corpus folder: a scratch one, so
            # the checked-in seeds (configs/ and corpus/) are only read.
            work = tempfile.mkdtemp(prefix="vehstab-fuzz-")
            print(f"fuzz_config: libFuzzer working corpus in {work}", file=sys.stderr)
            lib_args += [work, str(ROOT / "configs"), str(HERE / "corpus")]
        return run_atheris(atheris, lib_args, args.runs, crashes, args.seed)
    return run_mutate(args.runs if args.runs is not None else 100_000, args.seed, args.max_time, crashes)


if __name__ == "__main__":
    sys.exit(main())
