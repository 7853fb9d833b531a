#!/usr/bin/env python3
# Usage: scripts/long-functions.py crates/dicurve/src 100
"""Functions longer than N lines (from the `fn` line to its closing brace), test modules excluded."""
import os, re, sys
root, limit = sys.argv[1], int(sys.argv[2])
out = []
for dp, dn, fn in os.walk(root):
    for f in fn:
        if not f.endswith('.rs'): continue
        p = os.path.join(dp, f)
        lines = open(p).read().split('\n')
        # cut the test module
        cut = len(lines)
        for i, l in enumerate(lines):
            if l.startswith('#[cfg(test)]') and i + 1 < len(lines) and re.match(r'\s*(pub(\(\w+\))? )?mod ', lines[i + 1]):
                cut = i; break
        i = 0
        while i < cut:
            m = re.match(r'\s*(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?fn\s+(\w+)', lines[i])
            if m:
                depth = 0; started = False; j = i
                while j < cut:
                    s = re.sub(r'"(\\.|[^"\\])*"', '', lines[j]); s = re.sub(r'//.*', '', s)
                    for ch in s:
                        if ch == '{': depth += 1; started = True
                        elif ch == '}': depth -= 1
                    if started and depth == 0: break
                    if not started and s.rstrip().endswith(';'): break
                    j += 1
                if started: out.append((j - i + 1, os.path.relpath(p, root), m.group(5)))
                i = j + 1 if started else i + 1
            else:
                i += 1
out.sort(reverse=True)
big = [o for o in out if o[0] > limit]
print(f'{len(big)} functions over {limit} lines; longest:')
for n, p, name in big[:12]:
    print(f'  {n:4d}  {p}::{name}')
