"""``python -m pitsim``: the same command line as ``pitsim``."""

from pitsim.cli import main

if __name__ == "__main__":
    main()
