"""The ``hppf`` command: offline entry point with one subcommand per job."""
import sys
def main(argv=None):
    print("hppf")
    return 0
