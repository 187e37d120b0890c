"""The browser harness itself (tests/browser.py): it must see what it exists to see, or the
tests of the report and the replay viewer could pass on a broken page."""

from __future__ import annotations

import pytest

import browser

PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>t</title></head><body>
<canvas id="c" width="200" height="100"></canvas>
<script>
const g = document.getElementById("c").getContext("2d");
g.fillStyle = "#ffffff"; g.fillRect(0, 0, 200, 100);
g.fillStyle = "#1f77b4"; g.fillRect(20, 20, 60, 60);
g.fillStyle = "#d62728"; g.beginPath(); g.arc(140, 50, 30, 0, 6.3); g.fill();
window.answer = 6 * 7;
%s
</script></body></html>"""


def _write(tmp_path, extra: str = ""):
    path = tmp_path / "page.html"
    path.write_text(PAGE % extra)
    return path


def test_a_clean_page_is_clean_and_its_state_can_be_read(browser_page, tmp_path):
    log = browser.open_page(browser_page, _write(tmp_path))
    browser.assert_clean(log)
    assert browser_page.evaluate("window.answer") == 42
    assert browser.not_blank(browser_page.locator("#c").screenshot())


def test_console_errors_exceptions_and_failed_requests_are_caught(browser_page, tmp_path):
    extra = (
        'console.error("boom");\n'
        'const img = new Image(); img.src = "missing.png"; document.body.appendChild(img);\n'
        "null.x;"  # thrown before the load event, so seen before open_page returns
    )
    log = browser.open_page(browser_page, _write(tmp_path, extra))
    problems = "\n".join(log.problems())
    assert "console error: boom" in problems
    assert "missing.png" in problems
    assert "uncaught exception" in problems
    with pytest.raises(AssertionError):
        browser.assert_clean(log)


def test_a_blank_screenshot_is_blank(browser_page, tmp_path):
    path = tmp_path / "blank.html"
    path.write_text("<!doctype html><html><body style='background:#fff'></body></html>")
    browser.open_page(browser_page, path)
    assert not browser.not_blank(browser_page.screenshot())
