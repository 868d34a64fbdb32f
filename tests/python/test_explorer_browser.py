#!/usr/bin/env python3
"""Drives the navchain explorer page in a real Chromium with Playwright, against a running
testnet (docs/VIEWING.md, "The explorer"; run by crates/cli/tests/explorer_browser.rs).

What it proves:
- the page loads from the explorer (title, its script runs: the summary names the team);
- the map shows every robot of the team: one `[data-robot]` group per robot in the map's SVG,
  each placed at a reported pose, and the robots table has a row per robot;
- the block list advances: its newest height grows while the page is open;
- a block's transactions open: clicking a block that holds transactions lists them, each row
  with its kind, and their count equals the block's;
- nothing from the network is written as HTML: a probe checks that no element of the page
  carries an `on*` attribute and that no <script> was added beyond the page's own.

Usage: test_explorer_browser.py --url http://127.0.0.1:PORT/ --robots N --chromium PATH
       [--screenshots DIR] [--timeout S]
Prints one JSON line: {"ok": true, ...} (exit 0) or {"ok": false, "error": ...} (exit 1).
Playwright's own browser download is never used: Chromium comes from Debian's package
(scripts/install_chromium.sh) through `executable_path`.
"""

import argparse
import json
import os
import sys
import time

# With --screenshots: the newest height waited for before the screenshots, at most this long.
SCREENSHOT_HEIGHT = 30
SCREENSHOT_WAIT_S = 45.0


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def wait_for(page, predicate, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last:
            return last
        page.wait_for_timeout(250)
    raise Failure(f"timed out after {timeout_s:.0f} s waiting for {what} (last: {last!r})")


def newest_height(page):
    first = page.query_selector("#blocks tbody tr")
    return int(first.get_attribute("data-height")) if first else None


def run(url, robots, chromium, screenshots, timeout):
    from playwright.sync_api import sync_playwright

    result = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1500})
            errors = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url, wait_until="load")
            check(page.title() == "navchain explorer", f"title {page.title()!r}")
            wait_for(page, lambda: "team " in (page.text_content("#summary") or ""), timeout, "the summary")

            # Every robot on the map, at a reported pose, and in the table.
            def placed():
                n = page.eval_on_selector_all("#map [data-robot][data-placed=yes]", "els => els.length")
                return n if n >= robots else None

            wait_for(page, placed, timeout, f"{robots} robots placed on the map")
            names = sorted(page.eval_on_selector_all("#map [data-robot]", "els => els.map(e => e.getAttribute('data-robot'))"))
            check(names == sorted(f"r{i}" for i in range(robots)), f"map robots {names}")
            rows = page.eval_on_selector_all("#robots tbody tr", "els => els.length")
            check(rows == robots, f"robots table has {rows} rows, expected {robots}")
            landmarks = page.eval_on_selector_all("#map [data-landmark]", "els => els.length")
            check(landmarks > 0, "no landmark on the map")

            # The block list advances.
            first = wait_for(page, lambda: newest_height(page), timeout, "a final block")
            later = wait_for(page, lambda: (h := newest_height(page)) is not None and h > first and h, timeout, f"a block above {first}")
            result["heights"] = [first, later]

            # A block's transactions open.
            def block_with_txs():
                row = page.query_selector("#blocks tbody tr:not([data-txs='0'])")
                return row

            row = wait_for(page, block_with_txs, timeout, "a final block with transactions")
            height = int(row.get_attribute("data-height"))
            count = int(row.get_attribute("data-txs"))
            row.click()
            wait_for(page, lambda: page.eval_on_selector_all("#txs tbody tr[data-tx]", "els => els.length") > 0, timeout, f"the transactions of block {height}")
            check(page.text_content("#block-title") == f"Block {height}", f"block title {page.text_content('#block-title')!r}")
            kinds = page.eval_on_selector_all("#txs tbody tr[data-tx]", "els => els.map(e => e.getAttribute('data-kind'))")
            check(len(kinds) == min(count, 500), f"block {height}: {len(kinds)} rows for {count} transactions")
            check(all(k in ("Observe", "Assist", "NavOutcome", "Evidence") for k in kinds), f"kinds {kinds}")
            result["block"] = {"height": height, "transactions": count, "kinds": sorted(set(kinds))}

            # Nothing written as HTML: no event-handler attributes, only the page's own script.
            handlers = page.evaluate(
                "() => [...document.querySelectorAll('*')].filter(e => [...e.attributes].some(a => a.name.startsWith('on'))).length"
            )
            check(handlers == 0, f"{handlers} elements carry on* attributes")
            scripts = page.eval_on_selector_all("script", "els => els.map(e => e.getAttribute('src'))")
            check(scripts == ["/app.js"], f"scripts {scripts}")
            check(not errors, f"page errors: {errors}")

            if screenshots:
                # Screenshots for docs/VIEWING.md: let the team run until the stake and
                # navigability charts have some history (height SCREENSHOT_HEIGHT, or as far
                # as the run gets in SCREENSHOT_WAIT_S).
                try:
                    wait_for(page, lambda: (h := newest_height(page)) is not None and h >= SCREENSHOT_HEIGHT and h, SCREENSHOT_WAIT_S, f"height {SCREENSHOT_HEIGHT}")
                except Failure:
                    pass
                result["screenshot_height"] = newest_height(page)
                os.makedirs(screenshots, exist_ok=True)
                page.screenshot(path=os.path.join(screenshots, "explorer.png"), full_page=True)
                page.locator("#map-section").screenshot(path=os.path.join(screenshots, "explorer-map.png"))
                page.locator("#block-section").screenshot(path=os.path.join(screenshots, "explorer-block.png"))
                result["screenshots"] = screenshots
        finally:
            browser.close()
    result["robots"] = robots
    result["landmarks"] = landmarks
    return result


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--url", required=True)
    parser.add_argument("--robots", type=int, required=True)
    parser.add_argument("--chromium", required=True)
    parser.add_argument("--screenshots")
    parser.add_argument("--timeout", type=float, default=30.0)
    args = parser.parse_args()
    try:
        result = run(args.url, args.robots, args.chromium, args.screenshots, args.timeout)
    except Failure as e:
        print(json.dumps({"ok": False, "error": str(e)}))
        return 1
    print(json.dumps({"ok": True, **result}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
