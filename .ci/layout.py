#!/usr/bin/env python3
"""The workspace's layout rules, checked on the sources (ARCHITECTURE.md, "Invariants"):

1. No import cycle between the files of any crate: module A names module B through a `crate::`
   path (in a `use` or inline) and B names A, directly or around a longer loop. Inline test
   modules, `tests.rs` files and comments are left out (tests may reach anywhere).
2. The crate arrows point one way: each library crate's normal dependencies are within the set
   ARCHITECTURE.md allows it (read from its Cargo.toml); in particular offline never depends on
   daemon and no library crate depends on clap.
3. Sizes: no function over 80 lines, no struct over 16 fields, no source file over 1,000 lines
   (inline test modules and test files aside), src/main.rs under 200 lines, crates/daemon under
   10,000 lines. Known exceptions are listed in .ci/limits-allowed.txt, to be worked off; a new
   one fails, and so does a listed one that no longer exceeds (so the list only shrinks).

Usage: .ci/layout.py [ROOT]. Prints each problem and exits 1 if there is one."""
import glob, os, re, sys

root = sys.argv[1] if len(sys.argv) > 1 else "."
os.chdir(root)
problems = []

# Which workspace crates each crate may use (normal dependencies only).
ALLOWED = {
    "wave": set(),
    "kinematics": {"wave"},
    "stepper": set(),
    "format": {"stepper", "wave"},
    "plan": {"format", "kinematics", "wave", "stepper"},
    "rig": {"plan", "format", "wave", "stepper"},
    "daemon": {"rig", "plan", "format", "stepper", "kinematics", "wave"},
    "offline": {"plan", "format", "rig", "wave", "kinematics"},
}
WORKSPACE = set(ALLOWED)


def strip_tests(text):
    return re.sub(r"(?s)\n#\[cfg\(test\)\]\s*mod\s+tests\s*\{.*", "\n", text)


def product_files(src):
    return [p for p in sorted(glob.glob(os.path.join(src, "**", "*.rs"), recursive=True))
            if not p.endswith("/tests.rs") and "/tests/" not in p and not p.endswith("_tests.rs")]


def module_of(path, src):
    parts = os.path.relpath(path, src)[:-3].split(os.sep)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return tuple(parts)


# 1. Import cycles.
for src in sorted(glob.glob("crates/*/src")) + ["src"]:
    mods = {module_of(p, src): p for p in product_files(src)}
    edges = {m: set() for m in mods}
    for m, p in mods.items():
        text = re.sub(r"//[^\n]*", "", strip_tests(open(p).read()))
        names = [x.strip() for g in re.finditer(r"crate::\{([^}]*)\}", text) for x in g.group(1).split(",")]
        names += re.findall(r"crate::([A-Za-z_][\w:]*)", text)
        for n in names:
            segs = [s for s in n.split("::") if s and s != "self"]
            for k in range(len(segs), 0, -1):
                t = tuple(segs[:k])
                if t in mods and t != m:
                    if m[:len(t)] != t:
                        edges[m].add(t)
                    break
    index, low, stack, on, counter = {}, {}, [], set(), [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                names = sorted("::".join(c) or "lib" for c in comp)
                problems.append(f"{src}: modules import each other in a cycle: {', '.join(names)}")

    sys.setrecursionlimit(10000)
    for v in edges:
        if v not in index:
            strong(v)

# 2. Crate arrows.
for crate, allowed in ALLOWED.items():
    toml = open(f"crates/{crate}/Cargo.toml").read()
    deps = re.search(r"(?ms)^\[dependencies\]\n(.*?)(^\[|\Z)", toml)
    names = set(re.findall(r"(?m)^([A-Za-z0-9_-]+)\s*[.=]", deps.group(1) if deps else ""))
    for d in sorted(names & WORKSPACE - allowed):
        problems.append(f"crates/{crate}/Cargo.toml: depends on {d}, which ARCHITECTURE.md's arrows do not allow")
    if "clap" in names:
        problems.append(f"crates/{crate}/Cargo.toml: a library crate depends on clap (flags belong to the binary)")

# 3. Sizes.
measured = set()


def over(kind, path, name, size, limit):
    measured.add(f"{kind} {path} {name}")
    if size > limit:
        return f"{kind} {path} {name}"
    return None


exceed = {}
for p in [f for c in sorted(glob.glob("crates/*/src")) + ["src"] for f in product_files(c)]:
    lines = strip_tests(open(p).read()).split("\n")
    key = over("file", p, "-", len(lines), 1000)
    if key:
        exceed[key] = f"{p}: {len(lines)} lines (limit 1,000)"
    i = 0
    while i < len(lines):
        fn = re.match(r"\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)", lines[i])
        st = re.match(r"\s*(pub(\([^)]*\))?\s+)?struct\s+(\w+)[^;]*\{\s*$", lines[i])
        if fn or st:
            depth, started, j, fields = 0, False, i, 0
            while j < len(lines):
                s = re.sub(r"//.*", "", re.sub(r'"(\\.|[^"\\])*"', "", lines[j]))
                if st and depth == 1 and re.match(r"\s*(pub(\([^)]*\))?\s+)?\w+\s*:", s):
                    fields += 1
                depth += s.count("{") - s.count("}")
                started = started or "{" in s
                if fn and not started and s.rstrip().endswith(";"):
                    break
                if started and depth <= 0:
                    break
                j += 1
            if fn:
                key = over("fn", p, fn.group(6), j - i + 1, 80)
                if key:
                    exceed[key] = f"{p}: fn {fn.group(6)} has {j - i + 1} lines (limit 80)"
            else:
                key = over("struct", p, st.group(3), fields, 16)
                if key:
                    exceed[key] = f"{p}: struct {st.group(3)} has {fields} fields (limit 16)"
        i += 1

main_lines = len(open("src/main.rs").read().split("\n"))
if main_lines >= 200:
    problems.append(f"src/main.rs: {main_lines} lines (limit: under 200)")
daemon_lines = sum(len(open(p).read().split("\n")) for p in glob.glob("crates/daemon/src/**/*.rs", recursive=True))
if daemon_lines >= 10000:
    problems.append(f"crates/daemon: {daemon_lines} lines (limit: under 10,000)")

allowed_path = ".ci/limits-allowed.txt"
allowed = set()
if os.path.exists(allowed_path):
    allowed = {l.strip() for l in open(allowed_path) if l.strip() and not l.startswith("#")}
for key, text in sorted(exceed.items()):
    if key not in allowed:
        problems.append(text)
for key in sorted(allowed - set(exceed)):
    problems.append(f"{allowed_path}: '{key}' is within its limit now: take it off the list")

for p in problems:
    print(p)
sys.exit(1 if problems else 0)
