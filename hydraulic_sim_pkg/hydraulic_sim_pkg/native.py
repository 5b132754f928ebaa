"""Native copies of the compiled entry functions: run without importing numba.

A warm ``hydrig simulate`` spent most of its start-up importing numba (~0.3 s) and loading
its cache entries (typing the arguments, numba's runtime, ~0.15 s), to run machine code that
numba had already written to its disk cache. Here that machine code is linked, once, into a
shared library of its own and called through ``ctypes``:

- **What is linked.** The object code of the entry function's numba cache entry (the very
  code the JIT runs), with a small C wrapper that unpacks one array of 8-byte argument slots
  into the native function's arguments (numba's calling convention: a return slot, an
  exception slot, then every argument flattened: an array as meminfo, parent, size,
  itemsize, data, shape, strides; a tuple as its members; None as one pointer). The
  object's Python and C wrappers are never called; the symbols only they use (the Python
  C API, numba's helpers) are replaced by traps, so the library needs nothing but libm.
  Only functions without numba's runtime (``_nrt=False``: nothing allocated) qualify; a
  function whose own code calls anything outside libm is refused at the link.
- **When.** A call of an entry kernel (``physics.jit.kernel(network=True)``) whose argument
  types have no library yet runs the JIT as before and keeps a copy of its arguments before
  and after; at the process's exit the library is linked (gcc, ~1 s) and run on the copy of
  the arguments before, and only when every array and the return value equal the JIT's to
  the bit is it published. Nothing of this runs inside a timed loop.
- **Keying.** A library's name is a hash of every kernel module's source
  (``physics.jit.sources_hash``, the stamp of numba's own cache entries), this file, the
  function, its argument types, the numba and llvmlite versions, numba's code-generation
  settings in the environment and the processor; the same key is written into the library
  and checked at load. A stale or foreign library is never found or is refused; a missing
  one (a clean clone, another machine) means the JIT, as before.

``HYDRIG_AOT=0`` in the environment turns all of it off (neither load nor build);
``HYDRIG_AOT_DIR`` sets the directory (default: ``__pycache__/hydrig-aot`` in the package).
Linux on x86-64 with gcc only; elsewhere the JIT runs.
"""

from __future__ import annotations

import hashlib
import os
import struct
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

_HERE = Path(__file__).resolve()
ENABLED = (os.environ.get("HYDRIG_AOT", "1") != "0" and sys.platform == "linux"
           and os.uname().machine == "x86_64")

#: numba's status codes of a native function that returned normally (OK, and None)
_STATUS_OK = (0, -2)
#: libraries loaded in this process, by key (``None``: looked for, not there)
_LOADED: dict[str, NativeFunction | None] = {}
#: (dispatcher, name, types, stamp, args before, args after, result, an array changed)
_PENDING: list[tuple] = []


def directory() -> Path:
    """Where the libraries live."""
    env = os.environ.get("HYDRIG_AOT_DIR")
    return Path(env) if env else _HERE.parent / "__pycache__" / "hydrig-aot"


# -- argument types and slots ----------------------------------------------------------------
_DTYPES = {np.dtype(np.float64): "d", np.dtype(np.int64): "q", np.dtype(np.uint64): "Q"}


def _type_key(v, out: list[str]) -> bool:
    """Append ``v``'s numba type (as ``numba.typeof`` gives it for an argument) to ``out``;
    False for a value this module does not pass."""
    t = type(v)
    if v is None:
        out.append("n")
    elif t is bool or t is np.bool_:
        out.append("b")
    elif t is int or t is np.int64:
        if not -(1 << 63) <= int(v) < (1 << 63):
            return False
        out.append("i")
    elif t is float or t is np.float64:
        out.append("d")
    elif t is np.ndarray:
        ch = _DTYPES.get(v.dtype)
        if ch is None:
            return False
        fl = v.flags
        layout = "C" if fl.c_contiguous else "F" if fl.f_contiguous else "A"
        out.append(f"a{ch}{v.ndim}{layout}{'w' if fl.writeable else 'r'}"
                   f"{'a' if fl.aligned else 'u'}")
    elif t is tuple:
        out.append("(")
        for x in v:
            if not _type_key(x, out):
                return False
        out.append(")")
    else:
        return False
    return True


def type_key(args: tuple) -> str | None:
    """The argument types of a call as one string, or None if one is not covered."""
    out: list[str] = []
    return ",".join(out) if all(_type_key(a, out) for a in args) else None


def numba_type_key(t) -> str | None:
    """The same string for a numba type (the check at build time that the two agree)."""
    from numba.core import types

    if isinstance(t, types.NoneType):
        return "n"
    if isinstance(t, types.Boolean):
        return "b"
    if t == types.int64:
        return "i"
    if t == types.float64:
        return "d"
    if isinstance(t, types.Array):
        ch = {types.float64: "d", types.int64: "q", types.uint64: "Q"}.get(t.dtype)
        if ch is None:
            return None
        return f"a{ch}{t.ndim}{t.layout}{'w' if t.mutable else 'r'}{'a' if t.aligned else 'u'}"
    if isinstance(t, types.BaseTuple):
        parts = [numba_type_key(x) for x in t.types]
        return None if None in parts else ",".join(["(", *parts, ")"])
    return None


def _slots(v, kinds: list[str], vals: list) -> None:
    """Append ``v``'s flattened argument slots: kind (``p`` pointer, ``i`` int64, ``d``
    double, ``b`` int8) and value."""
    t = type(v)
    if v is None:
        kinds.append("p")
        vals.append(0)
    elif t is bool or t is np.bool_:
        kinds.append("b")
        vals.append(int(bool(v)))
    elif t is int or t is np.int64:
        kinds.append("i")
        vals.append(int(v))
    elif t is float or t is np.float64:
        kinds.append("d")
        vals.append(float(v))
    elif t is np.ndarray:  # meminfo, parent, nitems, itemsize, data, shape..., strides...
        kinds.extend("ppiip")
        vals.extend((0, 0, v.size, v.itemsize, v.__array_interface__["data"][0]))
        kinds.extend("i" * (2 * v.ndim))
        vals.extend(v.shape)
        vals.extend(v.strides)
    else:  # a tuple
        for x in v:
            _slots(x, kinds, vals)


def slot_kinds(args: tuple) -> str:
    """The kinds of the flattened argument slots of a call (``_slots``)."""
    kinds: list[str] = []
    for a in args:
        _slots(a, kinds, [])
    return "".join(kinds)


# -- the key ---------------------------------------------------------------------------------
def _versions() -> bytes:
    """numba's and llvmlite's version files (read, not imported) and numba's code-generation
    settings from the environment."""
    import importlib.util

    parts = []
    for mod in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(mod)
        f = Path(spec.origin).parent / "_version.py" if spec and spec.origin else None
        parts.append(f.read_bytes() if f is not None and f.is_file() else b"?")
    for var in ("NUMBA_OPT", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_BOUNDSCHECK",
                "NUMBA_FASTMATH", "NUMBA_LOOP_VECTORIZE", "NUMBA_SLP_VECTORIZE"):
        parts.append(f"{var}={os.environ.get(var, '')}".encode())
    return b"\0".join(parts)


def _cpu() -> bytes:
    """The processor's model and flags (of the first processor in /proc/cpuinfo)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return b"?"
    keep = [ln for ln in text.split("\n\n", 1)[0].splitlines()
            if ln.split(":")[0].strip() in ("vendor_id", "cpu family", "model", "model name",
                                            "flags")]
    return "\n".join(keep).encode()


_BASE: str | None = None


def key(name: str, types_key: str, stamp: str) -> str:
    """The library's key: ``name`` (module.qualname), its argument types, the kernel
    sources' ``stamp`` and everything else the machine code depends on."""
    global _BASE
    if _BASE is None:
        h = hashlib.sha256()
        for part in (_HERE.read_bytes(), _versions(), _cpu()):
            h.update(part)
            h.update(b"\0")
        _BASE = h.hexdigest()
    return hashlib.sha256("\0".join((_BASE, stamp, name, types_key)).encode()).hexdigest()


# -- loading and calling -----------------------------------------------------------------------
class NativeFunction:
    """An entry function's library: ``call(args)`` as the dispatcher would be called."""

    def __init__(self, path: Path, key: str, kinds: str, restype: str) -> None:
        import ctypes

        self._lib = ctypes.CDLL(str(path))
        stored = ctypes.c_char_p.in_dll(self._lib, "hydrig_aot_key").value
        if stored != key.encode():
            raise OSError(f"{path}: written for another key")
        if ctypes.c_char_p.in_dll(self._lib, "hydrig_aot_kinds").value != kinds.encode():
            raise OSError(f"{path}: another argument layout")
        self._fn = self._lib.hydrig_entry
        self._fn.restype = ctypes.c_int32
        self._fn.argtypes = (ctypes.c_void_p, ctypes.c_void_p)
        self.kinds, self.restype, self.path = kinds, restype, path
        self._ret = np.zeros(8, dtype=np.int64)  # a number, or a tuple of up to 8

    def __call__(self, args: tuple):
        kinds: list[str] = []
        vals: list = []
        for a in args:
            _slots(a, kinds, vals)
        if "".join(kinds) != self.kinds:
            raise TypeError("arguments of another layout")
        buf = np.empty(max(len(vals), 1), dtype=np.int64)
        dbl = buf.view(np.float64)
        for i, (k, v) in enumerate(zip(kinds, vals, strict=True)):
            if k == "d":
                dbl[i] = v
            else:
                buf[i] = v
        status = self._fn(self._ret.ctypes.data, buf.ctypes.data)
        if status not in _STATUS_OK:
            raise RuntimeError(f"{self.path.name}: the native function failed (status "
                               f"{status}); run with HYDRIG_AOT=0 for numba's message")
        return _result(self._ret, self.restype)


def library_path(name: str, k: str, stamp: str) -> Path:
    """The file of ``name``'s library of key ``k``: a hash of the kernel sources' stamp and
    of what else the key holds but the function and its types in its name, so a publish
    removes the libraries of ``name`` built from other sources."""
    key(name, "", stamp)  # (sets ``_BASE``)
    prefix = hashlib.sha256(f"{_BASE}\0{stamp}".encode()).hexdigest()[:16]
    return directory() / f"{name}-{prefix}-{k[:32]}.so"


def _result(ret: np.ndarray, restype: str):
    """The return value in the slots ``ret`` (``restype``: ``n`` None, ``i`` int64, ``d``
    float64, ``(`` and those for a tuple of numbers, 8 bytes each)."""
    if restype == "n":
        return None
    vals = [int(ret[j]) if c == "i" else float(ret[j:j + 1].view(np.float64)[0])
            for j, c in enumerate(restype.lstrip("("))]
    return tuple(vals) if restype.startswith("(") else vals[0]


def load(name: str, args: tuple, stamp: str) -> NativeFunction | None:
    """``name``'s library for the types of ``args`` under the kernel-sources ``stamp``, or
    None (none built, or refused)."""
    if not ENABLED:
        return None
    tk = type_key(args)
    if tk is None:
        return None
    k = key(name, tk, stamp)
    if k in _LOADED:
        return _LOADED[k]
    path = library_path(name, k, stamp)
    found = None
    if path.is_file():
        try:
            meta = (directory() / f"{path.name}.meta").read_text().split()
            found = NativeFunction(path, k, meta[0], meta[1])
        except (OSError, IndexError, AttributeError, ValueError):
            found = None
    _LOADED[k] = found
    return found


# -- building --------------------------------------------------------------------------------
def _copy(v, memo: dict | None = None):
    """A deep copy of the arrays in ``v`` (tuples rebuilt, scalars as they are), an array
    passed twice copied once (a record that is both a kind's row and a signal source)."""
    memo = {} if memo is None else memo
    if type(v) is np.ndarray:
        if id(v) not in memo:
            memo[id(v)] = v.copy(order="K")  # (an F-ordered array stays F-ordered)
        return memo[id(v)]
    if type(v) is tuple:
        return tuple(_copy(x, memo) for x in v)
    return v


def _unique_arrays(args: tuple) -> list[np.ndarray]:
    return list({id(a): a for a in _arrays(args, [])}.values())


def _overlapping(args: tuple) -> bool:
    """True when two distinct arrays of ``args`` may share memory (views of one buffer:
    a copy could not keep them together)."""
    arrays = _unique_arrays(args)
    return any(np.may_share_memory(a, b) for i, a in enumerate(arrays) for b in arrays[i + 1:])


def _arrays(v, out: list) -> list:
    if type(v) is np.ndarray:
        out.append(v)
    elif type(v) is tuple:
        for x in v:
            _arrays(x, out)
    return out


def _same(a, b) -> bool:
    """Every array of ``a`` and ``b`` equal to the bit."""
    xa, xb = _arrays(a, []), _arrays(b, [])
    return len(xa) == len(xb) and all(
        x.shape == y.shape and x.tobytes() == y.tobytes() for x, y in zip(xa, xb, strict=True))


def _same_value(a, b) -> bool:
    """Two return values equal to the bit (floats by their bytes: -0.0 is not 0.0)."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(_same_value(x, y) for x, y in zip(a, b, strict=True)))
    if isinstance(a, float) or isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return type(a) is type(b) and a == b


#: the largest call whose arguments are copied for the check (twice: before and after)
_MAX_RECORD = 128 << 20


def call_and_record(disp, name: str, args: tuple, stamp: str):
    """``disp(*args)`` (the JIT), keeping what the library's check at exit needs: a copy of
    the arguments before and after, and the result. Once per function and argument types
    in a process, for the first call that changed an array (a fair check: the loop's first
    call runs zero steps), else the first call (a function that only returns a value). Not
    in a ROS node (``rclpy`` imported: its exit is bounded by the launcher), nor for a call
    whose arrays are views of one another or larger than ``_MAX_RECORD`` bytes together."""
    tk = type_key(args) if ENABLED and "rclpy" not in sys.modules and _can_build() else None
    if tk is None:
        return disp(*args)
    at = next((i for i, p in enumerate(_PENDING) if p[1] == name and p[2] == tk), None)
    if at is not None and _PENDING[at][7]:  # a call that changed an array: kept already
        return disp(*args)
    if _overlapping(args) or sum(a.nbytes for a in _unique_arrays(args)) > _MAX_RECORD:
        return disp(*args)
    before = _copy(args)
    result = disp(*args)
    changed = not _same(before, args)
    entry = (disp, name, tk, stamp, before, _copy(args), result, changed)
    if at is None:
        if not _PENDING:
            import atexit

            atexit.register(build_pending)
        _PENDING.append(entry)
    elif changed:
        _PENDING[at] = entry
    return result


_GCC: str | bool | None = False


def _can_build() -> bool:
    global _GCC
    if _GCC is False:
        import shutil

        _GCC = shutil.which(os.environ.get("CC", "gcc"))
    return _GCC is not None


def build_pending() -> list[Path]:
    """Link, check and publish the libraries of the calls recorded (``call_and_record``);
    returns the published paths. A failure leaves the JIT to the next process."""
    done = []
    while _PENDING:
        disp, name, tk, stamp, before, after, result, _ = _PENDING.pop(0)
        try:
            path = build(disp, name, tk, stamp, before, after, result)
        except Exception as exc:  # never fail the run for a cache
            if os.environ.get("HYDRIG_AOT_DEBUG"):
                print(f"hydrig: no native {name}: {exc!r}", file=sys.stderr)
            path = None
        if path is not None:
            done.append(path)
    return done


def build(disp, name: str, tk: str, stamp: str, before: tuple, after: tuple,
          result) -> Path | None:
    """Link ``disp``'s cache entry for the types of ``before`` into a library, run it on a
    copy of ``before`` and publish it when it gives ``after`` and ``result`` to the bit."""
    import numba

    sig = tuple(numba.typeof(a) for a in before)
    if ",".join(filter(None, (numba_type_key(t) for t in sig))) != tk:
        return None  # this module's reading of the types is not numba's
    cres = disp.overloads.get(sig)
    if cres is None or cres.objectmode:
        return None  # (numba's runtime: its calls are needed symbols, which the link refuses)
    from numba.core import types

    def scalar(t) -> str | None:  # (a loop that can only return -1 gives Literal[int])
        if isinstance(t, types.Integer) and t.bitwidth == 64 and t.signed:
            return "i"
        return "d" if t == types.float64 else None

    rt = cres.signature.return_type
    if isinstance(rt, types.NoneType):
        restype = "n"
    elif isinstance(rt, types.BaseTuple) and 0 < len(rt) <= 8:  # a tuple of numbers
        parts = [scalar(t) for t in rt.types]
        restype = None if None in parts else "(" + "".join(parts)  # type: ignore[arg-type]
    else:
        restype = scalar(rt)
    ctx = cres.target_context
    cache = disp._cache
    data = cache._cache_file.load(cache._index_key(sig, ctx.codegen()))
    if data is None or data[0][1] != "object":
        return None
    obj = data[0][2][0]
    fnty = ctx.call_conv.get_function_type(cres.fndesc.restype, cres.fndesc.argtypes)
    if restype is None or (restype in "id"
                           and str(fnty.args[0]) != {"i": "i64*", "d": "double*"}[restype]):
        return None  # a return value this module does not read
    llvm_kinds = "".join(_llvm_kind(str(a)) for a in fnty.args[2:])
    kinds = slot_kinds(before)
    if llvm_kinds != kinds:
        return None  # the flattening here is not numba's
    import subprocess
    import tempfile

    k = key(name, tk, stamp)
    out_dir = directory()
    out_dir.mkdir(parents=True, exist_ok=True)
    final = library_path(name, k, stamp)
    with tempfile.TemporaryDirectory(dir=out_dir) as tmp:
        tmpd = Path(tmp)
        (tmpd / "fn.o").write_bytes(obj)
        symbol = cres.fndesc.mangled_name
        needed, undefined = _needed_symbols(obj, symbol)
        (tmpd / "entry.c").write_text(_wrapper_source(symbol, kinds, k, undefined - needed))
        lib = tmpd / "lib.so"
        cc = subprocess.run([str(_GCC), "-O1", "-shared", "-fPIC", "-fno-strict-aliasing",
                             "-o", str(lib), str(tmpd / "entry.c"), str(tmpd / "fn.o"),
                             "-Wl,-z,defs", "-Wl,-Bsymbolic", "-lm"],
                            capture_output=True, text=True, timeout=300)
        if cc.returncode != 0:
            raise RuntimeError(f"link failed: {cc.stderr.strip()[-2000:]}")
        staged = out_dir / f".{final.name}.{os.getpid()}"
        os.replace(lib, staged)
    try:
        fn = NativeFunction(staged, k, kinds, restype)
        trial = _copy(before)
        got = fn(trial)
        if not (_same(trial, after) and _same_value(got, result)):
            if os.environ.get("HYDRIG_AOT_DEBUG"):
                xa, xb = _arrays(trial, []), _arrays(after, [])
                bad = [i for i, (x, y) in enumerate(zip(xa, xb, strict=True))
                       if x.tobytes() != y.tobytes()]
                print(f"native {name}: {got!r} / {result!r}; arrays differing: {bad}",
                      file=sys.stderr)
            raise RuntimeError("the library's numbers differ from the JIT's")
        (out_dir / f"{final.name}.meta").write_text(f"{kinds} {restype}\n")
        os.replace(staged, final)
        prefix = final.name[:len(name) + 18]  # ``name-<sources and build>-``
        for old in out_dir.glob(f"{name}-*.so"):  # built from other sources: stale
            if not old.name.startswith(prefix):
                for f in (old, out_dir / f"{old.name}.meta"):
                    f.unlink(missing_ok=True)
    finally:
        if staged.exists():
            staged.unlink()
    return final


def _llvm_kind(t: str) -> str:
    """The slot kind of one LLVM argument type of numba's native function."""
    if t.endswith("*") or t == "ptr":
        return "p"
    return {"i64": "i", "double": "d", "i8": "b"}.get(t, "?")


_CTYPE = {"p": "void *", "i": "int64_t", "d": "double", "b": "int8_t"}
_READ = {"p": "(void *)(uintptr_t)a[{i}]", "i": "(int64_t)a[{i}]", "d": "dbl(a, {i})",
         "b": "(int8_t)a[{i}]"}


def _wrapper_source(symbol: str, kinds: str, k: str, stubs: set[str]) -> str:
    """The C wrapper: the key, the slot kinds, ``hydrig_entry`` and the traps."""
    params = ", ".join(["void *", "void *", *(_CTYPE[c] for c in kinds)])
    call = ", ".join(["ret", "&exc", *(_READ[c].format(i=i) for i, c in enumerate(kinds))])
    lines = [
        "#include <stdint.h>",
        "#include <string.h>",
        f'const char *hydrig_aot_key = "{k}";',
        f'const char *hydrig_aot_kinds = "{kinds}";',
        f'extern int32_t native({params}) __asm__("{symbol}");',
        "static inline double dbl(const uint64_t *a, int64_t i) "
        "{ double d; memcpy(&d, a + i, 8); return d; }",
        "int32_t hydrig_entry(void *ret, const uint64_t *a) {",
        "    void *exc = 0;",
        f"    return native({call});",
        "}",
    ]
    for s in sorted(stubs):  # used only by numba's Python and C wrappers, never called here
        lines.append(f'__attribute__((visibility("hidden"))) void stub_{_c_ident(s)}(void) '
                     f'__asm__("{s}");')
        lines.append(f"void stub_{_c_ident(s)}(void) {{ __builtin_trap(); }}")
    return "\n".join(lines) + "\n"


def _c_ident(s: str) -> str:
    return hashlib.sha1(s.encode()).hexdigest()


def _needed_symbols(obj: bytes, entry: str) -> tuple[set[str], set[str]]:
    """(the undefined symbols the code of ``entry`` and of the functions it references use,
    every undefined symbol) of an ELF64 little-endian relocatable object."""
    u16 = lambda o: struct.unpack_from("<H", obj, o)[0]  # noqa: E731
    shoff = struct.unpack_from("<Q", obj, 0x28)[0]
    shentsize, shnum = u16(0x3A), u16(0x3C)
    secs = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + i * shentsize) for i in range(shnum)]
    symtab = next(s for s in secs if s[1] == 2)  # SHT_SYMTAB
    strtab = secs[symtab[6]]

    def cstr(off: int) -> str:
        start = strtab[4] + off
        return obj[start:obj.index(b"\0", start)].decode()

    syms = []
    for i in range(symtab[5] // 24):
        name, info, _, shndx, value, size = struct.unpack_from("<IBBHQQ", obj, symtab[4] + 24 * i)
        syms.append((cstr(name), info & 0xF, shndx, value, size))
    funcs = [(s[2], s[3], s[3] + s[4], s[0]) for s in syms if s[1] == 2 and s[2] != 0]
    relas: dict[int, list] = {}
    for s in secs:
        if s[1] == 4:  # SHT_RELA: entries for section sh_info
            relas.setdefault(s[7], []).extend(
                struct.unpack_from("<QQq", obj, s[4] + 24 * j) for j in range(s[5] // 24))
    undefined = {s[0] for s in syms if s[2] == 0 and s[0]}
    needed: set[str] = set()
    todo = [f for f in funcs if f[3] == entry]
    seen: set[tuple] = set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        sec, lo, hi, _ = f
        for off, info, addend in relas.get(sec, ()):
            if not lo <= off < hi:
                continue
            name, typ, shndx, value, _ = syms[info >> 32]
            if shndx == 0:
                needed.add(name)
                continue
            target = value + addend if typ == 3 else value  # STT_SECTION: its offset
            todo.extend(g for g in funcs if g[0] == shndx and g[1] <= target < max(g[2], g[1] + 1))
    return needed, undefined


def entry_call(disp_of: Callable[[], object], name: str, args: tuple, stamp: str):
    """Call an entry function: its library when one is built for these argument types, else
    the dispatcher (``disp_of()``, made on demand) through :func:`call_and_record`."""
    fn = load(name, args, stamp)
    if fn is not None:
        return fn(args)
    return call_and_record(disp_of(), name, args, stamp)
