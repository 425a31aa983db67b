#!/usr/bin/env python3
"""Checks DIR/report.html of `sweep report DIR`: well-formed (every non-void tag closed, in
order), self-contained (every <img> src a data: URI; no external src/href, stylesheet or
script; the one link allowed is `<a href="explore.html">`, the page `sweep report` writes
beside a sweep's report, which must then be there), and every embedded image a PNG that decodes (signature, IHDR size). Each FIGURE
named after DIR must be among the embedded images (`<FIGURE>.png`, the alt text the report
gives it). Exit status 0 when all holds, 1 with the problems listed otherwise.

    python3 tests/check_report.py DIR [FIGURE ...]
"""

import base64
import binascii
import struct

import sys
from html.parser import HTMLParser
from pathlib import Path

VOID = {
    "area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
    "track", "wbr",
}


class Checker(HTMLParser):
    def __init__(self):
        self.explore_links = 0
        super().__init__(convert_charrefs=True)
        self.stack = []
        self.problems = []
        self.images = 0
        self.alts = set()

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
            else:
                self.check_png(src, a.get("alt") or "")
            self.alts.add(a.get("alt") or "")
        for key in ("src", "href"):
            v = a.get(key)
            if tag == "a" and key == "href" and v == "explore.html":
                self.explore_links += 1
                continue
            if v is not None and tag != "img" and not (v.startswith("data:") or v.startswith("#")):
                self.problems.append(f"{self.where()}: <{tag}> {key} is an external reference: {v!r}")
        if tag in ("script", "link", "iframe", "object"):
            self.problems.append(f"{self.where()}: <{tag}> not allowed in a self-contained report")
        if tag not in VOID:
            self.stack.append((tag, self.where()))

    def check_png(self, src, alt):
        head, _, data = src.partition(",")
        if head != "data:image/png;base64":
            self.problems.append(f"{self.where()}: <img alt={alt!r}> is not a base64 PNG: {head!r}")
            return
        try:
            png = base64.b64decode(data, validate=True)
        except binascii.Error as e:
            self.problems.append(f"{self.where()}: <img alt={alt!r}>: bad base64 ({e})")
            return
        if png[:8] != b"\x89PNG\r\n\x1a\n" or png[12:16] != b"IHDR":
            self.problems.append(f"{self.where()}: <img alt={alt!r}>: not a PNG")
            return
        width, height = struct.unpack(">II", png[16:24])
        if width == 0 or height == 0 or png[-8:-4] != b"IEND":
            self.problems.append(f"{self.where()}: <img alt={alt!r}>: empty or truncated PNG")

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
    if len(sys.argv) < 2:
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
    if c.explore_links and not (path.parent / "explore.html").is_file():
        c.problems.append("links explore.html, which is not beside it")
    if c.images == 0:
        c.problems.append("no figure embedded")
    for figure in sys.argv[2:]:
        if f"{figure}.png" not in c.alts:
            c.problems.append(f"figure {figure!r} not embedded")
    if c.problems:
        print(f"{path}: {len(c.problems)} problem(s)")
        for p in c.problems:
            print("  " + p)
        return 1
    print(f"{path}: well-formed, self-contained, {c.images} embedded figure(s), {len(text)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
