import sys

from .cli import entry

if __name__ == "__main__":   # not when a worker process imports it as its main module
    sys.exit(entry())
