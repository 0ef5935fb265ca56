"""The dashboard of `fleet serve --http` in a real headless Chromium (issue 23).

``fleet serve`` runs on the Drake sim at real time (the page may lag seconds behind on a loaded
machine; r1's 6 m drive lasts 12 s, so the cancel lands mid-drive) with the GP2 servers over Fast
DDS; Debian's ``chromium`` and ``chromedriver`` (``make setup`` installs them where apt and root
allow), driven by selenium, open the dashboard, submit a task through the page's form, see the
robot's marker move on the map, and press that task's cancel button. The API and the sim's ground
truth then show the task canceled and the robot at rest. With ``GP2_SCREENSHOT=path.png`` the
browser saves a screenshot of the page while the robots drive (README's picture).
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from rclpy.context import Context

from devkit.testing.fleet_system_probe import Watch, log_tail, rest_time, robots_mission, wait_for
from devkit.testing.http_probe import start_serve

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    not (CHROMIUM and CHROMEDRIVER),
    reason="needs Debian's chromium and chromium-driver (make setup installs them as root)",
)
#: Robots of the run: r1 gets the page's task, r2 and r3 work from the API meanwhile.
ROBOTS = [("r1", 0.0, 0.0), ("r2", 0.0, 1.5), ("r3", 0.0, -1.5)]


@pytest.fixture
def browser() -> Iterator[Any]:
    """A headless Chromium through chromedriver (no Selenium Manager: nothing is downloaded)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--window-size=1500,1000", "--force-device-scale-factor=1"):  # fmt: skip
        options.add_argument(arg)
    driver = webdriver.Chrome(options=options, service=Service(executable_path=CHROMEDRIVER))
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()


def _until(predicate: Callable[[], Any], timeout: float, what: str) -> Any:
    """Poll ``predicate`` (ignoring a page element replaced meanwhile) until it is truthy."""
    from selenium.common.exceptions import StaleElementReferenceException

    found: list[Any] = []

    def check() -> bool:
        """One try."""
        try:
            value = predicate()
        except StaleElementReferenceException:
            return False
        if value:
            found.append(value)
        return bool(value)

    assert wait_for(check, timeout), f"timed out waiting for {what}"
    return found[0]


def test_dashboard_submits_shows_and_cancels_a_task(
    browser: Any, ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Through the page: submit to r1, watch its marker move, cancel it; the robot stops.

    Then r3's in-service switch takes it out of service and back, as the API shows.
    """
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select

    mission = robots_mission(tmp_path / "dashboard.yaml", ROBOTS)
    watch = Watch(ros_context, [f"/{n}" for n, _, _ in ROBOTS])
    serve = start_serve(mission, tmp_path / "out", ros_env, tmp_path / "serve.log", "--rtf", "1")
    try:
        with serve.client() as client:
            browser.get(serve.url)
            _until(lambda: browser.find_element(By.TAG_NAME, "body").get_attribute(
                "data-connected") == "1", 30, "the event stream's hello")  # fmt: skip
            assert browser.find_element(By.ID, "mission").text == "dashboard"

            def marker_x() -> float:
                """r1's marker on the map: its world x as the page drew it."""
                return float(browser.find_element(By.ID, "robot-r1").get_attribute("data-x"))

            start_x = _until(lambda: marker_x() + 100.0, 10, "r1's marker") - 100.0
            # Work for the others (the picture shows their plans), from the API.
            for x, y, robot in ((2.5, 2.5, "r2"), (3.0, 1.0, "r2"), (2.5, -2.5, "r3")):
                body = {"stops": [{"x": x, "y": y}], "robot": robot}
                assert client.post("/api/tasks", json=body).status_code == 201
            # The page's form: a stop 6 m ahead of r1.
            for field, value in (("stop-x", "6"), ("stop-y", "0"), ("stop-heading", "0")):
                box = browser.find_element(By.ID, field)
                box.clear()
                box.send_keys(value)
            Select(browser.find_element(By.ID, "stop-robot")).select_by_value("r1")
            browser.find_element(By.ID, "send").click()
            task = _until(lambda: browser.find_element(By.TAG_NAME, "body").get_attribute(
                "data-last-task"), 20, "the submitted task's id")  # fmt: skip
            assert client.get(f"/api/tasks/{task}").json()["robot"] == "r1"
            _until(lambda: browser.find_elements(By.ID, f"task-{task}"), 20, "the task's row")
            _until(lambda: marker_x() > start_x + 0.5, 60, "r1's marker to move")
            _until(lambda: watch.driving("/r1"), 30, "r1 driving in the sim's ground truth")
            shot = os.environ.get("GP2_SCREENSHOT")
            if shot:
                time.sleep(1.0)  # a few more snapshots: trails on the map
                Path(shot).parent.mkdir(parents=True, exist_ok=True)
                assert browser.save_screenshot(shot), shot
            asked_wall, asked_sim = time.time(), watch.sim_time
            button = browser.find_element(By.CSS_SELECTOR, f'button.cancel[data-task="{task}"]')
            assert button.is_enabled()
            button.click()
            _until(lambda: browser.find_element(By.ID, f"task-{task}").get_attribute(
                "data-state") == "operator_canceled", 30, "the row to show the cancel")  # fmt: skip
            view = client.get(f"/api/tasks/{task}").json()
            assert (view["state"], view["ended"]) == ("operator_canceled", True), view
            assert view["stops"][0]["success"] is False
            # The sim's ground truth: r1 came to rest, short of the goal, after a zero command.
            assert wait_for(lambda: rest_time(watch.truth["/r1"], asked_sim) is not None, 30)
            assert any(c.wall >= asked_wall and c.v == 0.0 and c.w == 0.0
                       for c in watch.cmds["/r1"])  # fmt: skip
            assert watch.truth["/r1"][-1].x < 5.5
            robots = {r["name"]: r for r in client.get("/api/robots").json()}
            assert robots["r1"]["current"] != task
            # r3's in-service switch: off, then on again, as the API reports it.
            for wanted in (False, True):
                switch = browser.find_element(By.CSS_SELECTOR, 'input.service[data-robot="r3"]')
                assert switch.is_selected() != wanted
                switch.click()

                def r3_in_service() -> bool:
                    """r3's in_service as the API has it."""
                    return {r["name"]: r for r in client.get("/api/robots").json()}["r3"][
                        "in_service"
                    ]

                _until(lambda w=wanted: r3_in_service() == w, 20, f"r3 in_service={wanted}")
                _until(lambda w=wanted: browser.find_element(
                    By.CSS_SELECTOR, 'input.service[data-robot="r3"]').is_selected() == w,
                    10, "the switch to follow")  # fmt: skip
        # The page's errors while serve ran; then leave it, so that its event stream does not
        # try to reconnect to the stopped server (a refused connection the log would show).
        errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        browser.get("about:blank")
        assert serve.stop() == 130, log_tail(serve.log)
    finally:
        watch.close()
        serve.kill()
    assert not errors, errors
