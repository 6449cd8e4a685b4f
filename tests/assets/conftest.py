import os
from pathlib import Path

import pytest

VULKAN_ICD = Path(__file__).resolve().parents[2] / ".vulkan" / "lvp_icd.json"
if "VK_ICD_FILENAMES" not in os.environ and VULKAN_ICD.is_file():
    os.environ["VK_ICD_FILENAMES"] = str(VULKAN_ICD)


@pytest.fixture(scope="session")
def cache(tmp_path_factory) -> Path:
    """One asset cache for the whole session (building all 84 takes well under a second)."""
    return tmp_path_factory.mktemp("asset-cache")
