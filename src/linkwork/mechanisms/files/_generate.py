"""Regenerate the shipped mechanism files from the Python builders:

    python src/linkwork/mechanisms/files/_generate.py

Each ``<name>.toml`` here is ``dump_mechanism`` of a builder in ``linkwork.mechanisms``
(the list and the arguments are in ``linkwork.mechanisms.catalogue.shipped_builders``);
``tests/test_mechfile.py`` checks that regenerating gives identical files.
"""

from linkwork.mechanisms.catalogue import write_shipped_mechanisms

if __name__ == "__main__":
    for path in write_shipped_mechanisms().values():
        print(f"wrote {path}")
