#!/usr/bin/env bash
# Fetch Foxglove's published JSON schemas (@foxglove/schemas on the npm registry) into DIR,
# one FILE per type (FrameTransform.json, ...), for the tests that validate our MCAP topics.
set -euo pipefail
DIR=${1:?usage: fetch_foxglove_schemas.sh DIR}
VERSION=${FOXGLOVE_SCHEMAS_VERSION:-2.1.0}
if ! command -v npm >/dev/null || ! command -v node >/dev/null; then
    echo "fetch_foxglove_schemas: npm/node not found: the schema-validation tests will be skipped" >&2
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
( cd "$tmp" && npm pack --silent "@foxglove/schemas@$VERSION" >/dev/null && tar xzf foxglove-schemas-*.tgz )
mkdir -p "$DIR"
node -e '
const s = require(process.argv[1] + "/package/dist/jsonschema/index.js");
const fs = require("fs");
for (const [k, v] of Object.entries(s)) fs.writeFileSync(process.argv[2] + "/" + k + ".json", JSON.stringify(v, null, 1));
' "$tmp" "$DIR"
echo "$VERSION" > "$DIR/VERSION"
echo "fetched @foxglove/schemas $VERSION into $DIR"
