"""``python -m towerwind``: the command line (the same as the ``towerwind`` script)."""

from towerwind.cli import main

if __name__ == "__main__":
    main()
