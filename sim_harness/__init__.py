"""The SAPIEN 3 simulation harness: objects, grippers, camera, tasks, environment, data."""

from sim_harness.render import ensure_vulkan

ensure_vulkan()  # before anything initialises SAPIEN's renderer
