"""The suite's rules checked on small throwaway suites run in-process (pytester)."""

import pytest
import suite_rules

SKIPPING = {
    "test_skips": "import pytest\n\ndef test_fine():\n    pass\n\ndef test_skipped():\n    pytest.skip('no GPU here')\n",
    "test_module_skip": "import pytest\n\npytest.importorskip('no_such_module_anywhere')\n\ndef test_never():\n    pass\n",
}


def test_in_ci_an_unlisted_skip_fails_the_run(pytester, monkeypatch):
    pytester.makepyfile(**SKIPPING)
    monkeypatch.delenv("CI", raising=False)
    pytester.runpytest("-p", "suite_rules").assert_outcomes(passed=1, skipped=2)
    monkeypatch.setenv("CI", "true")
    result = pytester.runpytest("-p", "suite_rules", "test_skips.py")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*not in ALLOWED_SKIPS*no GPU here*"])
    result = pytester.runpytest("-p", "suite_rules", "test_module_skip.py")  # a whole file skipped: a collection error
    result.assert_outcomes(errors=1)
    result.stdout.fnmatch_lines(["*not in ALLOWED_SKIPS*no_such_module_anywhere*"])
    assert result.ret != 0


def test_in_ci_a_listed_skip_stays_a_skip(pytester, monkeypatch):
    pytester.makepyfile(**SKIPPING)
    monkeypatch.setenv("CI", "true")
    monkeypatch.setattr(
        suite_rules, "ALLOWED_SKIPS", {"test_skips.py::test_skipped": "CUDA only", "test_module_skip.py": "why"}
    )
    pytester.runpytest("-p", "suite_rules").assert_outcomes(passed=1, skipped=2)


# Each case is marked with what it does, so that only the inner suite's rule is at work.
@pytest.mark.parametrize(
    "body, marker",
    [
        pytest.param("import sapien\n\ndef test_a():\n    sapien.Scene()\n", "scene", marks=pytest.mark.scene),
        pytest.param(
            "import subprocess, sys\n\ndef test_a():\n    subprocess.run([sys.executable, '-c', 'pass'])\n",
            "subprocess",
            marks=pytest.mark.subprocess,
        ),
        pytest.param(
            "import socket\n\ndef test_a():\n    with socket.socket() as s:\n        s.bind(('127.0.0.1', 0))\n        s.listen()\n",
            "server",
            marks=pytest.mark.server,
        ),
    ],
    ids=["scene", "subprocess", "server"],
)
def test_an_unmarked_test_that_builds_a_scene_or_starts_a_process_or_server_fails(pytester, body, marker):
    pytester.makepyfile(test_tier=body)
    result = pytester.runpytest("-p", "suite_rules")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines([f"*mark it @pytest.mark.{marker}*"])
    pytester.makepyfile(test_tier=f"import pytest\n\npytestmark = pytest.mark.{marker}\n" + body)
    pytester.runpytest("-p", "suite_rules").assert_outcomes(passed=1)
