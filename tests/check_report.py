#!/usr/bin/env python3
"""Checks DIR/report.html of `sweep report DIR`: well-formed (every non-void tag closed, in
order), self-contained (every <img> src a data: URI; no external src/href, stylesheet or
script). Exit status 0 when it is, 1 with the problems listed otherwise.

    python3 tests/check_report.py DIR
"""

import sys
from html.parser import HTMLParser
from pathlib import Path

VOID = {
    "area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
    "track", "wbr",
}


class Checker(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack = []
        self.problems = []
        self.images = 0

    def where(self):
        line, col = self.getpos()
        return f"line {line}, column {col + 1}"

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images += 1
            src = a.get("src") or ""
            if not src.startswith("data:"):
                self.problems.append(f"{self.where()}: <img> src is not a data: URI: {src[:60]!r}")
        for key in ("src", "href"):
            v = a.get(key)
            if v is not None and tag != "img" and not (v.startswith("data:") or v.startswith("#")):
                self.problems.append(f"{self.where()}: <{tag}> {key} is an external reference: {v!r}")
        if tag in ("script", "link", "iframe", "object"):
            self.problems.append(f"{self.where()}: <{tag}> not allowed in a self-contained report")
        if tag not in VOID:
            self.stack.append((tag, self.where()))

    def handle_startendtag(self, tag, attrs):
        if tag not in VOID:
            self.problems.append(f"{self.where()}: <{tag}/> self-closed")
        self.handle_starttag(tag, attrs)
        if tag not in VOID:
            self.stack.pop()

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack:
            self.problems.append(f"{self.where()}: </{tag}> without an open tag")
            return
        open_tag, at = self.stack.pop()
        if open_tag != tag:
            self.problems.append(f"{self.where()}: </{tag}> closes <{open_tag}> opened at {at}")


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    path = Path(sys.argv[1]) / "report.html"
    if not path.is_file():
        print(f"{path}: missing")
        return 1
    text = path.read_text(encoding="utf-8")
    c = Checker()
    c.feed(text)
    c.close()
    for tag, at in c.stack:
        c.problems.append(f"<{tag}> opened at {at} never closed")
    if not text.lstrip().lower().startswith("<!doctype html>"):
        c.problems.append("no <!DOCTYPE html>")
    if c.images == 0:
        c.problems.append("no figure embedded")
    if c.problems:
        print(f"{path}: {len(c.problems)} problem(s)")
        for p in c.problems:
            print("  " + p)
        return 1
    print(f"{path}: well-formed, self-contained, {c.images} embedded figure(s), {len(text)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
