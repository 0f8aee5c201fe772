#!/usr/bin/env bash
# Install Foxglove's TypeScript MCAP readers (@mcap/core, and @mcap/support for zstd/lz4) from the
# npm registry into DIR/node_modules, for the tests that read our MCAPs with Foxglove's own code.
set -euo pipefail
DIR=${1:?usage: fetch_mcap_js.sh DIR}
CORE=${MCAP_CORE_VERSION:-2.2.2}
SUPPORT=${MCAP_SUPPORT_VERSION:-1.1.0}
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
    echo "fetch_mcap_js: npm/node not found: the Foxglove-reader tests will be skipped" >&2
    exit 0
fi
mkdir -p "$DIR"
npm install --silent --no-audit --no-fund --prefix "$DIR" "@mcap/core@$CORE" "@mcap/support@$SUPPORT" >/dev/null
echo "$CORE $SUPPORT" > "$DIR/VERSION"
echo "installed @mcap/core $CORE and @mcap/support $SUPPORT into $DIR"
