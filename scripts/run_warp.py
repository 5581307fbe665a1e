#!/usr/bin/env python
"""Main job: run the paper's experiments with the RL prior and/or RGB (see --help)."""
import sys

from rgb_warp.cli import main

if __name__ == "__main__":
    sys.exit(main())
