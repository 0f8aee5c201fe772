// Foxglove's own MCAP readers (@mcap/core, zstd/lz4 from @mcap/support) over each file named on
// the command line: the indexed reader (summary, index, every message) and the streaming reader
// (every record, front to back). One JSON line per file: counts, or the error.
// Usage: NODE_PATH=<dir>/node_modules node mcap_js_check.cjs FILE.mcap...
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");

async function check(path, decompressHandlers) {
  const fd = await fs.promises.open(path, "r");
  const out = { path };
  try {
    const size = (await fd.stat()).size;
    const readable = {
      size: async () => BigInt(size),
      read: async (offset, length) => {
        const buf = Buffer.alloc(Number(length));
        await fd.read(buf, 0, Number(length), Number(offset));
        return new Uint8Array(buf.buffer, buf.byteOffset, buf.byteLength);
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    let n = 0;
    for await (const _ of reader.readMessages()) n++;
    out.indexed_messages = n;
    out.statistics_messages = reader.statistics ? Number(reader.statistics.messageCount) : null;
    const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    stream.append(new Uint8Array(fs.readFileSync(path)));
    let m = 0, rec;
    while ((rec = stream.nextRecord()) !== undefined) if (rec.type === "Message") m++;
    out.stream_messages = m;
    out.stream_done = stream.done();
  } catch (e) {
    out.error = String(e && e.message ? e.message : e);
  } finally {
    await fd.close();
  }
  return out;
}

(async () => {
  const decompressHandlers = await loadDecompressHandlers();
  for (const p of process.argv.slice(2)) console.log(JSON.stringify(await check(p, decompressHandlers)));
})();
