"""The rftdem Python module for the scripts in this folder: as installed (or on PYTHONPATH), else
the one the repository's build made (build/python). The scripts take their statistics from it,
so they compute what the command's tables compute."""
import os
import sys

try:
    import rftdem
except ImportError:
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), "build", "python"))
    try:
        import rftdem
    except ImportError as e:
        sys.exit(f"{e}: build the project first (bash scripts/build.sh) or put the folder "
                 "holding the rftdem package on PYTHONPATH")

__all__ = ["rftdem"]
