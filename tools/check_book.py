#!/usr/bin/env python
"""Load every page of a built book in headless Chromium and report what is broken.

    python tools/check_book.py SITE_DIR [--screenshot PAGE.html:OUT.png]

The site is served by ``http.server`` on 127.0.0.1 (a free port) and driven by Playwright with
the system Chromium (``/usr/bin/chromium``, Debian package; ``$REFIMPL_CHROMIUM`` overrides;
Playwright's own browser download is never used). For every ``*.html`` page:

* math rendered: no raw TeX (``$$``, ``\\(``, ``\\[``, a ``\\command``, or ``$...$`` holding
  ``_ ^ \\ {``) in a text node outside code, and at least as many MathML elements, each with
  a non-empty box and no ``merror``, as ``book-manifest.json`` says the build put on the page;
* every ``<img>`` loaded (``complete`` and ``naturalWidth > 0``), and no fewer than the manifest's;
* every link into the site resolves: the file exists and its ``#fragment`` names an element;
* nothing in ``<main>`` is wider than the page at a 1280 px viewport (wide content must
  scroll in its own box);
* no JavaScript error, and no request left 127.0.0.1 (the site must work offline; any other
  host is blocked and reported).

Exit status 1 when anything is found; each problem is one line naming the page.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import json
import os
import socketserver
import sys
import threading
import urllib.parse
from pathlib import Path

CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]

# Runs in the page: what the checks need, gathered in one round trip.
PAGE_PROBE = r"""
() => {
  const skip = new Set(['CODE', 'PRE', 'SCRIPT', 'STYLE', 'TEXTAREA', 'math', 'MATH', 'NOSCRIPT']);
  const rawTex = [];
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  // $$, \( \[, a \command, or an inline $...$ holding TeX syntax (^ _ \ { ).
  const texRe = /\$\$|\\\(|\\\[|\\[A-Za-z]{2,}|\$[^$\s][^$]*[_^\\{][^$]*\$/;
  for (let n = walker.nextNode(); n; n = walker.nextNode()) {
    let p = n.parentElement, inside = false;
    while (p) { if (skip.has(p.tagName) || p.closest('math')) { inside = true; break; } p = p.parentElement; }
    if (inside) continue;
    // mdBook's hidden search UI and the sidebar are chrome, not content, but they are text too.
    const m = n.textContent.match(texRe);
    if (m) rawTex.push(n.textContent.trim().slice(0, 120));
  }
  const maths = Array.from(document.querySelectorAll('main math'));
  const emptyMath = maths.filter(m => { const r = m.getBoundingClientRect(); return !(r.width > 0 && r.height > 0); }).length;
  const merror = document.querySelectorAll('main merror').length;
  const imgs = Array.from(document.images).map(i => ({src: i.currentSrc || i.src, ok: i.complete && i.naturalWidth > 0}));
  const links = Array.from(document.querySelectorAll('a[href]')).map(a => a.href);
  const ids = Array.from(document.querySelectorAll('[id]')).map(e => e.id)
      .concat(Array.from(document.querySelectorAll('a[name]')).map(e => e.getAttribute('name')));
  // Overflow at this viewport: an element of <main> reaching past the right edge of <main>
  // that no scrolling or clipping ancestor inside <main> contains.
  const main = document.querySelector('main');
  const overflow = [];
  if (main) {
    const right = main.getBoundingClientRect().right + 1;
    for (const e of main.querySelectorAll('*')) {
      if (e.closest('math') && e.tagName.toLowerCase() !== 'math') continue;
      const r = e.getBoundingClientRect();
      if (!(r.width > 0) || r.right <= right) continue;
      let contained = false;
      for (let a = e.parentElement; a && a !== main; a = a.parentElement) {
        const ox = getComputedStyle(a).overflowX;
        if (ox === 'auto' || ox === 'scroll' || ox === 'hidden') { contained = true; break; }
      }
      if (!contained) overflow.push(`${e.tagName.toLowerCase()}${e.className && typeof e.className === 'string' ? '.' + e.className.split(' ')[0] : ''} ends at ${Math.round(r.right)} px > ${Math.round(right)}`);
      if (overflow.length >= 5) break;
    }
  }
  return {rawTex, nMath: maths.length, emptyMath, merror, imgs, links, ids, overflow};
}
"""


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # the check reports problems itself
        pass


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True

    def handle_error(self, request, client_address):
        # Chromium drops connections it no longer needs when a page is left mid-load; the
        # resulting broken pipe is not a problem of the site.
        if isinstance(sys.exc_info()[1], (BrokenPipeError, ConnectionResetError)):
            return
        super().handle_error(request, client_address)


def serve(site: Path):
    handler = functools.partial(_Quiet, directory=str(site))
    httpd = _Server(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    return httpd


def chromium_path() -> str:
    exe = os.environ.get("REFIMPL_CHROMIUM", "/usr/bin/chromium")
    if not Path(exe).exists():
        raise FileNotFoundError(f"Chromium not found at {exe} (apt-get install -y chromium, or set REFIMPL_CHROMIUM)")
    return exe


def check_site(site: Path, screenshot: tuple[str, Path] | None = None) -> list[str]:
    from playwright.sync_api import sync_playwright

    site = Path(site).resolve()
    manifest_path = site / "book-manifest.json"
    if not manifest_path.is_file():
        return [f"{site}: no book-manifest.json (not built by tools/build_book.py?)"]
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    pages = sorted(p.relative_to(site).as_posix() for p in site.rglob("*.html"))
    problems: list[str] = []
    httpd = serve(site)
    base = f"http://127.0.0.1:{httpd.server_address[1]}/"
    ids_of: dict[str, set[str]] = {}
    links_of: dict[str, list[str]] = {}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS, headless=True)
            ctx = browser.new_context(viewport={"width": 1280, "height": 900})
            outside: list[str] = []

            def route(r):
                if r.request.url.startswith(base) or r.request.url.startswith("data:"):
                    r.continue_()
                else:
                    outside.append(r.request.url)
                    r.abort()

            ctx.route("**/*", route)
            page = ctx.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            for rel in pages:
                outside.clear()
                errors.clear()
                resp = page.goto(base + rel, wait_until="load")
                if resp is None or resp.status != 200:
                    problems.append(f"{rel}: HTTP {resp.status if resp else 'no response'}")
                    continue
                info = page.evaluate(PAGE_PROBE)
                expect = manifest["pages"].get(rel, {"math": 0, "images": 0})
                for t in info["rawTex"][:5]:
                    problems.append(f"{rel}: raw TeX left in the text: {t!r}")
                if info["nMath"] < expect["math"]:
                    problems.append(f"{rel}: {info['nMath']} MathML elements, the build wrote {expect['math']}")
                if info["emptyMath"]:
                    problems.append(f"{rel}: {info['emptyMath']} math element(s) rendered with an empty box")
                if info["merror"]:
                    problems.append(f"{rel}: {info['merror']} <merror> element(s)")
                bad = [i["src"] for i in info["imgs"] if not i["ok"]]
                for src in bad:
                    problems.append(f"{rel}: image did not load: {src}")
                n_content_imgs = len(info["imgs"])
                if n_content_imgs < expect["images"]:
                    problems.append(f"{rel}: {n_content_imgs} images, the build wrote {expect['images']}")
                for o in info.get("overflow", []):
                    problems.append(f"{rel}: wider than the page at 1280 px: {o}")
                for url in sorted(set(outside)):
                    problems.append(f"{rel}: requested a resource outside the site: {url}")
                for e in errors:
                    problems.append(f"{rel}: JavaScript error: {e}")
                ids_of[rel] = set(info["ids"])
                links_of[rel] = info["links"]
                if screenshot and rel == screenshot[0]:
                    page.screenshot(path=str(screenshot[1]), full_page=False)
            browser.close()
    finally:
        httpd.shutdown()
        httpd.server_close()
    problems += _check_links(site, base, links_of, ids_of)
    return problems


#: Terms a reader of the notes searches for; the book's search must answer each with a chapter
#: first and keep the verification report out of the first three (tests/test_book.py).
SEARCH_PROBES = ("holonomy", "Poincaré", "Hodge decomposition", "Whitney", "Bochner",
                 "trivial connection", "cotan")

SEARCH_PROBE = r"""
(q) => {
  const idx = elasticlunr.Index.load(window.search.index);
  return idx.search(q, window.search.search_options).map(r => [window.search.doc_urls[r.ref], r.score]);
}
"""


def search_ranking(site: Path, terms=SEARCH_PROBES) -> dict[str, list[tuple[str, float]]]:
    """{term: [(page#anchor, score), ...] best first}: mdBook's own search (its elasticlunr
    index and the options of book.toml) run in headless Chromium on the built ``site``."""
    from playwright.sync_api import sync_playwright

    site = Path(site).resolve()
    index_js = sorted(site.glob("searchindex*.js"))
    if not index_js:
        raise FileNotFoundError(f"{site}: no searchindex*.js (search disabled in book.toml?)")
    httpd = serve(site)
    base = f"http://127.0.0.1:{httpd.server_address[1]}/"
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS, headless=True)
            page = browser.new_page()
            page.goto(base + "index.html", wait_until="load")
            page.add_script_tag(url=base + index_js[0].name)
            page.wait_for_function("() => window.search && window.search.index && window.elasticlunr")
            out = {t: [(u, float(sc)) for u, sc in page.evaluate(SEARCH_PROBE, t)] for t in terms}
            browser.close()
    finally:
        httpd.shutdown()
        httpd.server_close()
    return out


def _check_links(site: Path, base: str, links_of: dict[str, list[str]], ids_of: dict[str, set[str]]) -> list[str]:
    problems = []
    for rel, links in links_of.items():
        for href in sorted(set(links)):
            if not href.startswith(base):
                continue  # external (e.g. the licence links of mdBook's icons): not ours to resolve
            url = urllib.parse.urlsplit(href[len(base):])
            target = urllib.parse.unquote(url.path) or "index.html"
            if target.endswith("/"):
                target += "index.html"
            path = site / target
            if not path.is_file():
                problems.append(f"{rel}: broken link {href[len(base):]} (no file {target})")
                continue
            frag = urllib.parse.unquote(url.fragment)
            if frag and target.endswith(".html") and frag not in ids_of.get(target, set()):
                problems.append(f"{rel}: broken link {href[len(base):]} (no element id {frag!r} in {target})")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("site", type=Path)
    ap.add_argument("--screenshot", help="PAGE.html:OUT.png -- also save a screenshot of that page")
    args = ap.parse_args(argv)
    shot = None
    if args.screenshot:
        pagename, _, out = args.screenshot.partition(":")
        shot = (pagename, Path(out))
    problems = check_site(args.site, shot)
    for p in problems:
        print(p)
    print(f"{len(problems)} problem(s) in {args.site}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
