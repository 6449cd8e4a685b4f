"""Finding a Vulkan device for SAPIEN's renderer: the GPU's driver, else Mesa's CPU lavapipe.

``scripts/setup_vulkan.sh`` (run by ``make``) installs lavapipe into ``.vulkan/``; this module
points the Vulkan loader at it unless the user already chose a driver, and turns SAPIEN's
terse "failed to find a rendering device" into an error that says how to fix it.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
LAVAPIPE_ICD = REPO_ROOT / ".vulkan" / "lvp_icd.json"
SYSTEM_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")

HOW_TO_FIX = (
    "SAPIEN found no Vulkan rendering device. On a machine without a GPU, install the CPU "
    "driver with `bash scripts/setup_vulkan.sh` (make demo/test do it), or point "
    "VK_ICD_FILENAMES at a Mesa lavapipe >= 23 ICD json (Debian bookworm's own 22.3 is too old). "
    "On a GPU machine, install the vendor's Vulkan driver."
)


class RenderDeviceError(RuntimeError):
    pass


def _has_system_driver() -> bool:
    return any(glob.glob(os.path.join(d, "*.json")) for d in SYSTEM_ICD_DIRS)


def ensure_vulkan() -> None:
    """Select lavapipe when no driver was chosen and no system driver is installed."""
    if os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES"):
        return
    if LAVAPIPE_ICD.exists() and not _has_system_driver():
        os.environ["VK_ICD_FILENAMES"] = str(LAVAPIPE_ICD)


def create_scene():
    """A default SAPIEN scene (PhysX on the CPU plus a renderer), or an error with the fix."""
    ensure_vulkan()
    import sapien

    try:
        return sapien.Scene()
    except RuntimeError as err:
        if "rendering device" in str(err):
            raise RenderDeviceError(f"{HOW_TO_FIX} (SAPIEN said: {err})") from err
        raise
