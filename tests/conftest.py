"""The suite's order: the slow tests first (stable otherwise), so that pytest-xdist's workers
start on them and the short tests fill in around them, instead of a long test starting last
while the other workers stand idle."""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
