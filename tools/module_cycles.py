#!/usr/bin/env python3
"""File-level module edges inside each crate of the workspace (crates/*/src, src), from
`use crate::/super::/self::` trees and inline `crate::`/`super::` paths, with inline modules
(`mod tests { use super::*; }`) resolved and `#[cfg(test)]` modules left out (a unit
test may use what uses its file); prints the cycles (strongly connected components) and
exits 1 on one not in KNOWN, or prints every edge with --edges.
usage: module_cycles.py [--edges] [ROOT]"""
import os, re, sys
from collections import defaultdict
def strip_mask(s):
    """same-length copy with comments and strings blanked (for scanning)"""
    out = list(s); i = 0; n = len(s)
    while i < n:
        if s.startswith('//', i):
            j = s.find('\n', i); j = n if j < 0 else j
            # keep doc comments scannable? blank them
            for k in range(i, j): out[k] = ' '
            i = j
        elif s.startswith('/*', i):
            j = s.find('*/', i); j = n if j < 0 else j + 2
            for k in range(i, j):
                if out[k] != '\n': out[k] = ' '
            i = j
        elif s[i] == '"' or (s[i] == 'r' and re.match(r'r#*"', s[i:i+5]) and (i == 0 or not (s[i-1].isalnum() or s[i-1]=='_'))):
            m = re.match(r'r(#*)"', s[i:i+10])
            if m:
                end = '"' + m.group(1); j = s.find(end, i + len(m.group(0)))
                j = n if j < 0 else j + len(end)
            else:
                j = i + 1
                while j < n and s[j] != '"':
                    j += 2 if s[j] == '\\' else 1
                j += 1
            for k in range(i+1, j-1):
                if out[k] != '\n': out[k] = ' '
            i = j
        elif s[i] == "'" and re.match(r"'(\\.|[^\\'])'", s[i:i+4]):
            m = re.match(r"'(\\[^']*|[^\\'])'", s[i:i+12]); i += len(m.group(0)) if m else 1
        else:
            i += 1
    return ''.join(out)

def inline_mods(masked):
    """list of (start, end, name) for inline `mod name {` blocks"""
    res = []
    for m in re.finditer(r'\bmod\s+(\w+)\s*\{', masked):
        d = 0
        for j in range(m.end()-1, len(masked)):
            if masked[j] == '{': d += 1
            elif masked[j] == '}':
                d -= 1
                if d == 0: res.append((m.start(), j, m.group(1))); break
    return res

def mod_at(pos, filemod, mods):
    cur = list(filemod)
    for (a, b, name) in sorted(mods):
        if a < pos < b: cur.append(name)
    return cur

def split_top(t):
    parts=[]; d=0; cur=''
    for ch in t:
        if ch=='{': d+=1
        if ch=='}': d-=1
        if ch==',' and d==0: parts.append(cur); cur=''
        else: cur+=ch
    if cur.strip(): parts.append(cur)
    return parts

def expand(tree, prefix=()):
    tree = ' '.join(tree.split())
    out = []
    if tree.endswith('}'):
        i = tree.index('{')
        pre = [s.strip() for s in tree[:i].split('::') if s.strip()]
        for part in split_top(tree[i+1:-1]):
            out += expand(part, prefix + tuple(pre))
        return out
    alias = None
    m = re.match(r'^(.*?)\s+as\s+(\w+)$', tree)
    if m: tree, alias = m.group(1), m.group(2)
    segs = list(prefix) + [s.strip() for s in tree.split('::') if s.strip()]
    return [(segs, alias)]


# Cycles known and not cut yet, as the sorted names printed below.
KNOWN = {
    # The click tool (issue 23) and the mask being edited call each other.
    ('app:annotate::click_tool', 'app:annotate::session'),
}

def test_spans(masked, inl):
    """(start, end) of the inline modules `inl` under `#[cfg(test)]`"""
    before = re.compile(r'#\[cfg\(test\)\]\s*(?:pub(?:\([^)]*\))?\s+)?$')
    return [(a, b) for a, b, _ in inl if before.search(masked[max(0, a - 80):a])]

def file_mod(rel):
    parts = rel[:-3].split('/')
    if parts[-1] in ('mod', 'lib', 'main'): parts = parts[:-1]
    return tuple(parts)

def crate_edges(src):
    files = {}
    for dp, _, fs in os.walk(src):
        for f in fs:
            if f.endswith('.rs'):
                p = os.path.join(dp, f)
                files[file_mod(os.path.relpath(p, src))] = p
    mods = set(files)
    def target(full):
        for k in range(len(full), -1, -1):
            if tuple(full[:k]) in mods: return tuple(full[:k])
        return None
    edges = defaultdict(set)
    for mod, p in files.items():
        text = open(p).read()
        masked = strip_mask(text)
        inl = inline_mods(masked)
        tests = test_spans(masked, inl)
        def resolve(segs, pos):
            if any(a <= pos < b for a, b in tests): return
            cur = mod_at(pos, list(mod), inl)
            if segs[0] == 'crate': full = segs[1:]
            elif segs[0] in ('super', 'self'):
                base = list(cur); i = 0
                while i < len(segs) and segs[i] in ('super', 'self'):
                    if segs[i] == 'super': base = base[:-1]
                    i += 1
                full = base + segs[i:]
            else: return
            t = target(full)
            if t is not None and t != mod and t != mod[:len(t)]:
                edges[mod].add(t)
        spans = []
        for m in re.finditer(r'\buse\s+((?:crate|super|self)\b[^;]*);', masked):
            spans.append((m.start(), m.end()))
            for segs, _ in expand(text[m.start(1):m.end(1)]):
                if segs and segs[-1] in ('self', '*'): segs = segs[:-1]
                if segs: resolve(segs, m.start())
        for m in re.finditer(r'(?<![\w:$])((?:crate|super)(?:::\w+)+)', masked):
            if any(a <= m.start() < b for a, b in spans): continue
            resolve(m.group(1).split('::'), m.start())
    return edges

def sccs(E):
    idx, low, st, on, res, c = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(100000)
    def sc(v):
        idx[v] = low[v] = c[0]; c[0] += 1; st.append(v); on.add(v)
        for w in E.get(v, ()):
            if w not in idx: sc(w); low[v] = min(low[v], low[w])
            elif w in on: low[v] = min(low[v], idx[w])
        if low[v] == idx[v]:
            comp = []
            while True:
                w = st.pop(); on.discard(w); comp.append(w)
                if w == v: break
            if len(comp) > 1: res.append(sorted(comp))
    for v in sorted(set(E) | {w for ws in E.values() for w in ws}):
        if v not in idx: sc(v)
    return res

args = [a for a in sys.argv[1:] if not a.startswith('--')]
root = args[0] if args else '.'
srcs = [('regseg', os.path.join(root, 'src'))] + sorted(
    (d, os.path.join(root, 'crates', d, 'src')) for d in (os.listdir(os.path.join(root, 'crates')) if os.path.isdir(os.path.join(root, 'crates')) else []))
found = 0
for name, src in srcs:
    E = crate_edges(src)
    show = lambda m: name + ':' + ('::'.join(m) or '(lib)')
    if '--edges' in sys.argv:
        for a in sorted(E):
            print(show(a), '->', ' '.join(show(b) for b in sorted(E[a])))
        continue
    for comp in sccs(E):
        names = tuple(show(m) for m in comp)
        if names in KNOWN:
            print('known cycle:', ' '.join(names))
            continue
        found += 1
        print('cycle:', ' '.join(names))
if '--edges' not in sys.argv:
    print(f'{found} cycle(s)')
    sys.exit(1 if found else 0)
