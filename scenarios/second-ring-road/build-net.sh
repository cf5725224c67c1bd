#!/usr/bin/env bash
# Rebuilds intersection.net.xml from the plain XML files (needs SUMO's netconvert).
set -euo pipefail
cd "$(dirname "$0")"
netconvert -n intersection.nod.xml -e intersection.edg.xml -x intersection.con.xml \
  --no-turnarounds true --offset.disable-normalization true -o intersection.net.xml
