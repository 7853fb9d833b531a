#!/usr/bin/env python3
# Usage: scripts/import-circles.py [crates/dicurve/src] [-v]
"""File-level import graph of the library and its cycles (strongly connected components).
An edge F -> G when F names an item of G (through `use` or a path in code); edges from a module
to its own submodules (declarations, re-exports) are left out; re-exports are followed to the
file that defines the item."""
import os, re, sys
root = sys.argv[1] if len(sys.argv) > 1 else 'crates/dicurve/src'
files = {}
for dp, dn, fn in os.walk(root):
    for f in fn:
        if f.endswith('.rs'):
            p = os.path.join(dp, f)
            rel = os.path.relpath(p, root)[:-3].split('/')
            if rel[-1] in ('mod', 'lib'):
                rel = rel[:-1]
            files[tuple(rel)] = p
def strip(t):
    t = re.sub(r'//[^\n]*', '', t)
    t = re.sub(r'"(\\.|[^"\\])*"', '""', t)
    # drop #[cfg(test)] mod tests { ... } at the end (approx: from '#[cfg(test)]\nmod' to end)
    m = re.search(r'#\[cfg\(test\)\]\s*(pub(\([^)]*\))?\s+)?mod \w+\s*\{', t)
    if m: t = t[:m.start()]
    return t
text = {m: strip(open(p).read()) for m, p in files.items()}
# re-exports: module -> name -> defining module
reexp = {}
for m, t in text.items():
    for g in re.finditer(r'pub(?:\([^)]*\))?\s+use\s+([^;]+);', t):
        body = g.group(1).strip()
        def expand(prefix, s):
            s = s.strip()
            if '{' in s:
                i = s.index('{'); pre = s[:i]
                inner = s[i+1:s.rindex('}')]
                depth = 0; parts = []; cur = ''
                for ch in inner:
                    if ch == '{': depth += 1
                    if ch == '}': depth -= 1
                    if ch == ',' and depth == 0: parts.append(cur); cur = ''
                    else: cur += ch
                parts.append(cur)
                out = []
                for q in parts:
                    if q.strip(): out += expand(prefix + pre, q)
                return out
            return [prefix + s]
        for path in expand('', body):
            path = path.split(' as ')[0].strip()
            segs = path.split('::')
            reexp.setdefault(m, {})[segs[-1]] = segs
def resolve(cur, segs, depth=0):
    """The module of the file that defines segs (relative to cur)."""
    if not segs: return None
    if segs[0] == 'crate': base = (); segs = segs[1:]
    elif segs[0] == 'super':
        base = cur
        while segs and segs[0] == 'super':
            base = base[:-1]; segs = segs[1:]
    elif segs[0] == 'self': base = cur; segs = segs[1:]
    else:
        base = cur
        if (cur + (segs[0],)) not in files:
            return None
    mod = base
    i = 0
    while i < len(segs) and (mod + (segs[i],)) in files:
        mod = mod + (segs[i],); i += 1
    if i < len(segs) and depth < 5:
        name = segs[i]
        r = reexp.get(mod, {}).get(name)
        if r and r[0] not in ('std', 'rayon', 'serde'):
            got = resolve(mod, r, depth + 1)
            if got is not None: return got
    return mod
edges = {m: set() for m in files}
why = {}
for m, t in text.items():
    paths = set()
    for g in re.finditer(r'\buse\s+([^;]+);', t):
        body = g.group(1)
        body = re.sub(r'\s+', '', body)
        def expand2(prefix, s):
            if '{' in s:
                i = s.index('{'); pre = s[:i]; inner = s[i+1:s.rindex('}')]
                depth = 0; parts = []; cur = ''
                for ch in inner:
                    if ch == '{': depth += 1
                    if ch == '}': depth -= 1
                    if ch == ',' and depth == 0: parts.append(cur); cur = ''
                    else: cur += ch
                parts.append(cur)
                out = []
                for q in parts:
                    if q: out += expand2(prefix + pre, q)
                return out
            return [prefix + s]
        for p in expand2('', body):
            paths.add(p.split('as')[0] if False else re.sub(r'as\w+$', '', p))
    for g in re.finditer(r'\b((?:crate|super|self)(?:::\w+)+)', t):
        paths.add(g.group(1))
    for p in paths:
        segs = [s for s in p.split('::') if s and s != '*']
        r = resolve(m, segs)
        if r is None or r == m: continue
        if r[:len(m)] == m: continue   # own submodule
        edges[m].add(r)
        why.setdefault((m, r), set()).add(p)
# Tarjan
idx = {}; low = {}; st = []; on = set(); sccs = []; c = [0]
sys.setrecursionlimit(10000)
def sc(v):
    idx[v] = low[v] = c[0]; c[0] += 1; st.append(v); on.add(v)
    for w in edges[v]:
        if w not in idx: sc(w); low[v] = min(low[v], low[w])
        elif w in on: low[v] = min(low[v], idx[w])
    if low[v] == idx[v]:
        comp = []
        while True:
            w = st.pop(); on.discard(w); comp.append(w)
            if w == v: break
        if len(comp) > 1: sccs.append(comp)
for v in files:
    if v not in idx: sc(v)
name = lambda m: '::'.join(m) or 'lib'
print(f'{len(sccs)} import circles between files')
for comp in sccs:
    print('  {' + ', '.join(sorted(name(m) for m in comp)) + '}')
    if '-v' in sys.argv:
        for m in comp:
            for x in sorted(edges[m]):
                if x in comp: print('     ', name(m), '->', name(x), sorted(why[(m, x)])[:6])
