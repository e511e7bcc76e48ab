"""What machine a benchmark ran on (shared by the bench scripts)."""
import pathlib


def cpu_model():
    """The CPU's model name from /proc/cpuinfo, or "unknown"."""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"
