#!/bin/sh
# test_structure.sh - the tree keeps its structure (scripts/structure-check.py):
# no dependency cycle between compilation units (from the objects' symbols),
# the layers daemon -> proto -> core and daemon -> config -> core, no file
# including another module's private header, no C file over 800 lines
# without a 'long-file: REASON' note.
# Run by scripts/run-tests.sh (SHG_BUILD names the build directory).
B=${SHG_BUILD:-build}
exec python3 "$(dirname "$0")/../scripts/structure-check.py" "$B"
