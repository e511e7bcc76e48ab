"""`make run`: the main job. Until the live graph exists this checks the interface
contract across two processes (see interface_probe)."""
import sys

from gaze_intent_nodes.tools import interface_probe

if __name__ == "__main__":
    sys.exit(interface_probe.main([]))
