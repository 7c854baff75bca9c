"""Courses (terrain issue, section 2): regions along x walked end to end, per-region velocity, and the mistakes a
user can make in a `course = [...]` table."""

from __future__ import annotations

import pytest

from tests.fmu.test_courses import course_scenario
from tests.helpers import hexapod


@pytest.mark.parametrize("robot, key, message", [
    ('course = [{ length = 1.0, terain = "flat" }, { terrain = "soft_sand" }]', "components.robot.course[0].terain",
     "unknown key"),
    ('course = [{ length = -1.0 }, { terrain = "soft_sand" }]', "components.robot.course[0].length",
     "positive number"),
    ('course = [{ terrain = "flat" }, { terrain = "soft_sand" }]', "components.robot.course[0].length", "missing"),
    ('course = [{ length = 1.0, terrain = "mud" }]', "components.robot.course[0].terrain", "unknown terrain"),
    ('course = [{ length = 1.0, slope_deg = 60.0 }]', "components.robot.course[0].slope_deg", "within +-45"),
    ("course = [" + ", ".join(["{ length = 1.0 }"] * 9) + "]", "components.robot.course", "1 to 8 regions"),
    ('terrain = "flat"\ncourse = [{ length = 1.0 }, { terrain = "soft_sand" }]', "components.robot.course",
     "both set"),
])
def test_course_mistakes_name_the_key(tmp_path, robot, key, message, cpg_fmu_path, robot_fmu_path):
    path = tmp_path / "course.toml"
    path.write_text(course_scenario(robot))
    result = hexapod("run", str(path), "--no-log")
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"{key}:" in result.stderr.replace("\n", "") and message in result.stderr.replace("\n", " ")
