"""Shared fixtures."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_cache_home(tmp_path_factory):
    """Keep every test's results cache (the default one too, and that of the CLI in a
    subprocess) out of the user's own cache folder."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("xdg-cache")))
        yield


_SUMMARY = pytest.StashKey[list]()


@pytest.fixture
def summary(request):
    """A list of lines that the session prints in its terminal summary (measured
    figures a test reports, such as the closed-loop properties' worst margin)."""
    return request.config.stash.setdefault(_SUMMARY, [])


def pytest_sessionfinish(session):
    """On a pytest-xdist worker: hand the measured lines to the controller."""
    if hasattr(session.config, "workeroutput"):
        session.config.workeroutput["measured"] = session.config.stash.get(_SUMMARY, [])


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """On the pytest-xdist controller: collect a worker's measured lines."""
    lines = getattr(node, "workeroutput", {}).get("measured", [])
    node.config.stash.setdefault(_SUMMARY, []).extend(lines)


def pytest_terminal_summary(terminalreporter, config):
    lines = config.stash.get(_SUMMARY, [])
    if lines:
        terminalreporter.section("measured")
        for line in lines:
            terminalreporter.write_line(line)
