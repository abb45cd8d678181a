#!/usr/bin/env python3
"""Every relative [text](path) link in the given Markdown files must exist, and a #anchor must
name a heading there (GitHub's rule: lower case, punctuation dropped, spaces to hyphens).
Usage: python3 .ci/doc_links.py README.md CONTRIBUTING.md ARCHITECTURE.md docs/*.md"""
import re, sys, os
def anchors(path):
    out=set()
    for line in open(path, encoding='utf-8'):
        m=re.match(r'^(#+)\s+(.*)', line)
        if m:
            t=m.group(2).strip().lower()
            t=re.sub(r'[^\w\- ]','',t).replace(' ','-')
            out.add(t)
    return out
bad=0
for f in sys.argv[1:]:
    text=open(f,encoding='utf-8').read()
    text=re.sub(r'```.*?```','',text,flags=re.S)
    for m in re.finditer(r'\]\(([^)\s]+)\)', text):
        target=m.group(1)
        if re.match(r'^[a-z]+:', target): continue
        path,_,anchor=target.partition('#')
        full=os.path.normpath(os.path.join(os.path.dirname(f), path)) if path else f
        if not os.path.exists(full):
            print(f'{f}: missing {target}'); bad+=1; continue
        if anchor and full.endswith('.md') and anchor not in anchors(full):
            print(f'{f}: no anchor {target}'); bad+=1
sys.exit(1 if bad else 0)
