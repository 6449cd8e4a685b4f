"""The SAPIEN 3 simulation harness: objects, grippers, camera, tasks, environment, data."""

import warnings

from sim_harness.render import ensure_vulkan

# SAPIEN falls back to its bundled Vulkan loader, which is what we want; its warning about
# the missing system loader only alarms users.
warnings.filterwarnings("ignore", message="Failed to find system libvulkan")
ensure_vulkan()  # before anything initialises SAPIEN's renderer
