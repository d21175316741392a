#!/bin/sh
# Installs the Python component into ./stage (DESTDIR) and imports the package from there, outside
# the source and build trees: `cmake --install` puts a working package where the Python looks.
# Arguments: CMAKE BUILD_DIR INSTALL_DIR (absolute, as configured) PYTHON
set -eu
cmake=$1 build=$2 dir=$3 python=$4
stage=$(pwd)/stage
rm -rf "$stage"
DESTDIR=$stage "$cmake" --install "$build" --component python >/dev/null
cd /
PYTHONPATH=$stage$dir "$python" -c "
import sys, anamorph
assert anamorph.__file__.startswith(sys.argv[1]), anamorph.__file__
assert anamorph.Field().weights((0, 0)).shape == (0,)
print('imported', anamorph.__file__)" "$stage$dir/anamorph"
