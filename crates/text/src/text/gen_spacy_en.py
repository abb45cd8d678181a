#!/usr/bin/env python3
"""Writes spacy_en.rs: the rule tables of spaCy's English tokenizer (`spacy.blank("en")`,
the same rule set as `en_core_web_sm`'s tokenizer) as plain Rust data.

Run from the repository root with the project's venv (`./dev setup` installs spaCy):

    .venv/bin/python crates/text/src/text/gen_spacy_en.py > crates/text/src/text/spacy_en.rs
    cargo fmt

Every character class of the prefix, suffix and infix patterns (and Python's notion of
whitespace, `str.isspace`) is expanded here, by asking Python's `re` about every code point,
into sorted code-point ranges, so the Rust side needs no regex look-arounds and matches
exactly the characters Python matches. Bodies are literals (tried in order), a class, or
`\\.\\.+`. Special cases (tokenizer exceptions) are written as `(text, [orths])`, sorted.
"""

import re
import sys

import spacy
from spacy.attrs import ORTH
from spacy.lang import char_classes
from spacy.lang.tokenizer_exceptions import URL_PATTERN


def class_ranges(atom):
    r = re.compile(atom)
    out = []
    for cp in range(0x110000):
        if 0xD800 <= cp <= 0xDFFF:
            continue
        if r.fullmatch(chr(cp)):
            if out and out[-1][1] == cp - 1:
                out[-1][1] = cp
            else:
                out.append([cp, cp])
    return out


def whitespace_ranges():
    out = []
    for cp in range(0x110000):
        if 0xD800 <= cp <= 0xDFFF:
            continue
        if chr(cp).isspace():
            if out and out[-1][1] == cp - 1:
                out[-1][1] = cp
            else:
                out.append([cp, cp])
    return out


def class_end(p, i):
    """p[i] == '['; the index after the matching ']'."""
    j = i + 1
    if p[j] == "^":
        j += 1
    if p[j] == "]":
        j += 1
    while p[j] != "]":
        j += 2 if p[j] == "\\" else 1
    return j + 1


def group_end(p, i):
    """p[i] == '('; the index after the matching ')', skipping classes."""
    depth = 0
    j = i
    while True:
        c = p[j]
        if c == "\\":
            j += 2
            continue
        if c == "[":
            j = class_end(p, j)
            continue
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
            if depth == 0:
                return j + 1
        j += 1


def atoms(p):
    """Single-character atoms of a look-around: classes, escapes, literal characters."""
    out = []
    i = 0
    while i < len(p):
        if p[i] == "[":
            j = class_end(p, i)
        elif p[i] == "\\":
            j = i + 2
        else:
            j = i + 1
        out.append(p[i:j])
        i = j
    return out


CLASSES = {}


def class_id(atom):
    if atom not in CLASSES:
        CLASSES[atom] = (len(CLASSES), class_ranges(atom))
    return CLASSES[atom][0]


def unescape(lit):
    return re.sub(r"\\(.)", r"\1", lit)


def parse_rule(p):
    behind = []
    ahead = None
    if p.startswith("(?<="):
        e = group_end(p, 0)
        behind = [class_id(a) for a in atoms(p[4 : e - 1])]
        p = p[e:]
    m = re.search(r"\(\?([=!])(\[[^\]]*\])\)$", p)
    if m:
        ahead = (m.group(1) == "!", class_id(m.group(2)))
        p = p[: m.start()]
    if p == r"\.\.+":
        body = ("DotRun", None)
    elif p.startswith("[") and class_end(p, 0) == len(p):
        body = ("Class", class_id(p))
    elif p.startswith("(?:") and group_end(p, 0) == len(p):
        alts = [unescape(a) for a in p[3:-1].split("|")]
        body = ("Literals", alts)
    else:
        body = ("Literals", [unescape(p)])
    if body[0] == "Literals":
        for lit in body[1]:
            assert re.fullmatch(p, lit), (p, lit)
    return behind, body, ahead


def rust_str(s):
    out = []
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif c.isprintable() and not c.isspace() or c == " ":
            out.append(c)
        else:
            out.append("\\u{%x}" % ord(c))
    return '"' + "".join(out) + '"'


def rust_rule(rule):
    behind, body, ahead = rule
    b = "&[" + ", ".join("C%d" % i for i in behind) + "]"
    if body[0] == "DotRun":
        bd = "Body::DotRun"
    elif body[0] == "Class":
        bd = "Body::Class(C%d)" % body[1]
    else:
        bd = "Body::Literals(&[" + ", ".join(rust_str(s) for s in body[1]) + "])"
    if ahead is None:
        a = "None"
    else:
        a = "Some((%s, C%d))" % ("true" if ahead[0] else "false", ahead[1])
    return "    Rule { behind: %s, body: %s, ahead: %s }," % (b, bd, a)


def to_rust(p):
    return re.sub(r"\\u([0-9a-fA-F]{4})", r"\\x{\1}", p)


def rust_url_patterns():
    """URL_PATTERN for the Rust regex crate, which has no look-arounds: the pattern is
    `^PROTO? AUTH? (?:EXCLUSIONS IP | HOST) PORT? PATH?$`; returned as the pattern with
    HOST only, `^PROTO? AUTH?$`, `^IP PORT? PATH?$`, and the exclusions as one pattern
    anchored at the IP's start (`is_url` tries every place the IP may start)."""
    p = URL_PATTERN
    exclusions = [
        r"(?!(?:10|127)(?:\.\d{1,3}){3})",
        r"(?!(?:169\.254|192\.168)(?:\.\d{1,3}){2})",
        r"(?!172\.(?:1[6-9]|2\d|3[0-1])(?:\.\d{1,3}){2})",
    ]
    start = p.index(exclusions[0])
    assert p[start - 3 : start] == "(?:", p[start - 3 : start]
    for ex in exclusions:
        assert p.startswith(ex, start), ex
        p = p[:start] + p[start + len(ex) :]
    group = start - 3
    end = group_end(p, group)
    inner = p[group + 3 : end - 1]
    depth, bar = 0, None
    i = 0
    while i < len(inner):
        c = inner[i]
        if c == "\\":
            i += 2
            continue
        if c == "[":
            i = class_end(inner, i)
            continue
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        elif c == "|" and depth == 0:
            bar = i
            break
        i += 1
    ip, host = inner[:bar], inner[bar + 1 :]
    head, tail = p[:group], p[end:]
    for part in (head, ip, host, tail):
        assert "(?!" not in part and "(?=" not in part and "(?<" not in part, part
    excluded = "^(?:" + "|".join(ex[3:-1] for ex in exclusions) + ")"
    assert head.startswith("^") and tail.endswith("$")
    return (
        to_rust(head + "(?:" + host + ")" + tail),
        to_rust(head + "$"),
        to_rust("^(?:" + ip + ")" + tail),
        to_rust(excluded),
    )


def main():
    nlp = spacy.blank("en")
    d = nlp.Defaults
    prefixes = [parse_rule(p) for p in d.prefixes if p.strip()]
    suffixes = [parse_rule(p) for p in d.suffixes if p.strip()]
    infixes = [parse_rule(p) for p in d.infixes if p.strip()]
    rules = nlp.tokenizer.rules
    specials = sorted((k, [t[ORTH] for t in v]) for k, v in rules.items())
    ws = whitespace_ranges()
    w = sys.stdout.write
    w("// @generated by crates/text/src/text/gen_spacy_en.py from spaCy %s (MIT licence,\n" % spacy.__version__)
    w("// Copyright (C) 2016-2024 ExplosionAI GmbH, 2016 spaCy GmbH, 2015 Matthew Honnibal):\n")
    w("// the rule set of `spacy.blank(\"en\")`. Do not edit; regenerate.\n\n")
    w("#![allow(clippy::all)]\n#![cfg_attr(rustfmt, rustfmt_skip)]\n\n")
    w("use super::{Body, Rule};\n\n")
    w("pub const SPACY_VERSION: &str = %s;\n\n" % rust_str(spacy.__version__))
    w("/// Python's `str.isspace`.\n")
    w("pub static WHITESPACE: &[(u32, u32)] = &[%s];\n\n" % ", ".join("(%d, %d)" % tuple(r) for r in ws))
    for atom, (i, ranges) in sorted(CLASSES.items(), key=lambda kv: kv[1][0]):
        w("/// `%s`\n" % (atom if len(atom) < 60 else atom[:60] + "...").replace("\n", " "))
        w("static C%d: &[(u32, u32)] = &[%s];\n" % (i, ", ".join("(%d, %d)" % tuple(r) for r in ranges)))
    w("\n")
    for name, rs in [("PREFIXES", prefixes), ("SUFFIXES", suffixes), ("INFIXES", infixes)]:
        w("pub static %s: &[Rule] = &[\n" % name)
        for r in rs:
            w(rust_rule(r) + "\n")
        w("];\n\n")
    w("/// Tokenizer exceptions: text -> token texts, sorted by text (binary search).\n")
    w("pub static SPECIALS: &[(&str, &[&str])] = &[\n")
    for k, v in specials:
        w("    (%s, &[%s]),\n" % (rust_str(k), ", ".join(rust_str(s) for s in v)))
    w("];\n\n")
    host, head, ip, excluded = rust_url_patterns()
    w("/// spaCy's URL_MATCH for the Rust regex crate, in parts (no look-arounds): a URL\n")
    w("/// with a host name; the protocol and user part before an IP address; an IP\n")
    w("/// address with port and path; the private-network addresses that may not start\n")
    w("/// the IP branch.\n")
    w("pub const URL_HOST_PATTERN: &str = %s;\n" % rust_str(host))
    w("pub const URL_HEAD_PATTERN: &str = %s;\n" % rust_str(head))
    w("pub const URL_IP_PATTERN: &str = %s;\n" % rust_str(ip))
    w("pub const URL_IP_EXCLUDED: &str = %s;\n" % rust_str(excluded))


if __name__ == "__main__":
    main()
