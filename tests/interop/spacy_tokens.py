"""Compares regseg's tokens (core::text, spaCy rules) with spaCy's own English tokenizer.

Usage: spacy_tokens.py DIR. DIR/ours.json is a list of {"source", "id", "command",
"tokens"}; writes DIR/result.json: {"spacy": version, "commands": N, "identical": K,
"disagreements": [{"source", "id", "command", "ours", "spacy"}, ...]}.
"""

import json
import sys
from pathlib import Path

import spacy


def main():
    d = Path(sys.argv[1])
    ours = json.loads((d / "ours.json").read_text(encoding="utf-8"))
    nlp = spacy.blank("en")
    disagreements = []
    for c in ours:
        theirs = [t.text for t in nlp(c["command"])]
        if theirs != c["tokens"]:
            disagreements.append(
                {
                    "source": c["source"],
                    "id": c["id"],
                    "command": c["command"],
                    "ours": c["tokens"],
                    "spacy": theirs,
                }
            )
    result = {
        "spacy": spacy.__version__,
        "commands": len(ours),
        "identical": len(ours) - len(disagreements),
        "disagreements": disagreements,
    }
    (d / "result.json").write_text(json.dumps(result, ensure_ascii=False), encoding="utf-8")


if __name__ == "__main__":
    main()
