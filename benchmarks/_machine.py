"""The machine a benchmark ran on, for its table's caption."""

import os
import platform


def cpu() -> str:
    """The CPU model and core count, e.g. "Intel(R) Xeon(R) Processor, 2 cores"."""
    name = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            name = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{name}, {os.cpu_count()} cores"
