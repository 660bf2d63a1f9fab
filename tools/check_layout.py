"""Check the built book in a real browser: offline math, and nothing wider than the text column.

Opens every page of ``_build/html`` in headless Chromium (driven by Playwright)
at a 1,280 px wide window, with every request that is not a file of the build
refused, as on a machine without a network, and checks that

- the page asks for nothing outside the build (a refused request is reported);
- every equation is typeset (MathJax turned each ``.math`` element into an
  ``mjx-container`` without ``mjx-merror``);
- no table, displayed equation or figure is wider than the text column: each
  one's own width (``scrollWidth`` for tables, the typeset formula's box for
  equations) against the width of the article it sits in.

It prints one line per problem, with the page and the element, and a summary,
and exits with status 1 when there are problems (2 when it cannot run).

Usage: ``python tools/check_layout.py [--html _build/html] [--chromium /usr/bin/chromium]``
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

WIDTH, HEIGHT = 1280, 900
# pixels a measured width may exceed the column by (sub-pixel rounding of the layout)
SLACK = 2

MEASURE = """
() => {
  const article = document.querySelector('article.bd-article') || document.querySelector('main');
  const style = getComputedStyle(article);
  const column = article.clientWidth - parseFloat(style.paddingLeft) - parseFloat(style.paddingRight);
  const label = (el) => {
    const id = el.id || (el.closest('section[id]') || {}).id || '';
    const text = (el.innerText || el.textContent || '').replace(/\\s+/g, ' ').trim().slice(0, 60);
    return (id ? '#' + id + ' ' : '') + JSON.stringify(text);
  };
  const wide = [];
  for (const t of article.querySelectorAll('table')) {
    const w = Math.max(t.scrollWidth, t.getBoundingClientRect().width);
    if (w > column) wide.push(['table', w, label(t)]);
  }
  for (const m of article.querySelectorAll('mjx-container[display="true"] > mjx-math')) {
    const w = m.getBoundingClientRect().width;
    if (w > column) wide.push(['equation', w, label(m.closest('.math') || m)]);
  }
  for (const img of article.querySelectorAll('img')) {
    const w = img.getBoundingClientRect().width;
    if (w > column) wide.push(['image', w, img.getAttribute('src') || '']);
  }
  const maths = article.querySelectorAll('.math');
  let untypeset = 0;
  const errors = [];
  for (const m of maths) {
    if (!m.querySelector('mjx-container')) untypeset += 1;
    if (m.querySelector('mjx-merror')) errors.push(label(m));
  }
  return {column, wide, maths: maths.length, untypeset, errors};
}
"""


def check_page(page, path: Path, html: Path) -> tuple[list[str], dict]:
    refused: list[str] = []
    root = html.resolve().as_uri()

    def route(r):
        if r.request.url.startswith(root) or r.request.url.startswith("data:"):
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort()

    page.unroute("**/*")
    page.route("**/*", route)
    page.goto(path.resolve().as_uri(), wait_until="load")
    page.wait_for_function(
        "() => !document.querySelector('.math') || (window.MathJax && MathJax.startup && MathJax.startup.promise)",
        timeout=30_000)
    page.evaluate("() => window.MathJax && MathJax.startup ? MathJax.startup.promise : null")
    result = page.evaluate(MEASURE)
    name = path.relative_to(html)
    problems = [f"{name}: asks the network for {url}" for url in refused]
    if result["untypeset"]:
        problems.append(f"{name}: {result['untypeset']} of {result['maths']} equations not typeset")
    problems += [f"{name}: equation with a MathJax error: {e}" for e in result["errors"]]
    problems += [f"{name}: {kind} {w:.0f} px wide in a {result['column']:.0f} px column: {what}"
                 for kind, w, what in result["wide"] if w > result["column"] + SLACK]
    return problems, result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--html", type=Path, default=Path("_build/html"), help="the built book")
    parser.add_argument("--chromium", default=shutil.which("chromium") or shutil.which("chromium-browser"),
                        help="the Chromium executable (default: chromium on the PATH)")
    args = parser.parse_args(argv)
    pages = sorted(p for p in args.html.rglob("*.html")
                   if not {"_static", "_sources", "_images"} & set(p.relative_to(args.html).parts)
                   and p.name not in ("genindex.html", "search.html", "py-modindex.html")
                   and 'http-equiv="Refresh"' not in p.read_text(encoding="utf-8", errors="replace")[:2000])
    if not pages:
        print(f"check_layout: {args.html}: no built pages (run `make book` first)", file=sys.stderr)
        return 2
    if not args.chromium or not Path(args.chromium).exists():
        print("check_layout: --chromium: no Chromium found (Debian: apt install chromium)", file=sys.stderr)
        return 2
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("check_layout: the Python package playwright is not installed", file=sys.stderr)
        return 2
    problems: list[str] = []
    n_tables = n_maths = 0
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=args.chromium, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
        for path in pages:
            found, result = check_page(page, path, args.html)
            problems += found
            n_maths += result["maths"]
            print(f"{path.relative_to(args.html)}: column {result['column']:.0f} px, {result['maths']} equations, "
                  f"{len(found)} problems", flush=True)
        browser.close()
    for line in problems:
        print(line)
    print(f"{len(pages)} pages, {n_maths} equations at {WIDTH} px: {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
