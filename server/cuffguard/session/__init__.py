"""Server-side runtime: the device hub (which devices are there, their latest state), the shared models
(force grid, robot reach maps) and one runner thread per live session on the core's pipeline."""
