"""`make mutation`'s score: per module, killed share against the target, survivors needing a reason."""

from mutation_score import module_of, report


def test_modules_are_named_by_the_mutants_prefix_for_functions_and_methods():
    assert module_of("chicken_traffic.geometry.x_path_progress__mutmut_17") == "chicken_traffic.geometry"
    assert module_of("vehicle_io.tracking.xǁTrackerǁupdate__mutmut_3") == "vehicle_io.tracking"


def test_a_survivor_is_a_problem_until_it_is_listed_as_equivalent():
    # nine killed (one of them by a timeout) and one survivor out of ten: 90% meets the target exactly
    found = {f"pkg.mod.x_f__mutmut_{i}": "killed" for i in range(1, 9)}
    found["pkg.mod.x_f__mutmut_9"] = "timeout"
    found["pkg.mod.x_f__mutmut_10"] = "survived"
    lines, unexplained, below = report(found, {})
    assert unexplained == ["pkg.mod.x_f__mutmut_10: survived"] and below == []
    assert "| pkg.mod | 10 | 9 | 0 | 1 | 90.0% |" in lines
    lines, unexplained, below = report(found, {"pkg.mod.x_f__mutmut_10": "why"})
    assert unexplained == [] and "| all | 10 | 9 | 1 | 0 | 90.0% |" in lines


def test_a_module_below_the_target_fails_even_when_every_survivor_is_explained():
    # eight of ten killed is 80%; listing the other two as equivalent does not lift the killed share
    found = {f"pkg.mod.x_f__mutmut_{i}": "killed" for i in range(1, 9)}
    found |= {"pkg.mod.x_f__mutmut_9": "no tests", "pkg.mod.x_f__mutmut_10": "suspicious"}
    _, unexplained, below = report(found, {"pkg.mod.x_f__mutmut_9": "why", "pkg.mod.x_f__mutmut_10": "why"})
    assert unexplained == [] and below == ["pkg.mod"]
