#!/usr/bin/env node
// Open MCAP files the way Foxglove does and print one JSON line per file.
//
//   node read_mcap.mjs FILE.mcap...
//
// Each file is opened with @mcap/core's McapIndexedReader (summary, chunk indexes, message
// indexes), every message is read through readMessages with @mcap/support's decompress
// handlers (CRCs validated), every channel's schema is parsed with @foxglove/rosmsg
// (ros2msg, `ros2: true`) and every message is decoded with @foxglove/rosmsg2-serialization's
// MessageReader (CDR). Metadata and attachments are read too.
//
// Output per file: {"file", "ok": true, "messages": total, "topics": {topic: count},
// "metadata": n, "attachments": n} or {"file", "ok": false, "error": "..."}.
// Exit status: 0 when every file opened, 1 when one failed, 2 for a usage error.

import { open } from "node:fs/promises";

import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse as parseMessageDefinition } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

/** An @mcap/core IReadable over a node file handle (offsets and sizes in bytes, as BigInt). */
class FileHandleReadable {
  constructor(handle) {
    this.handle = handle;
  }

  async size() {
    return BigInt((await this.handle.stat()).size);
  }

  async read(offset, size) {
    const length = Number(size);
    const buffer = new Uint8Array(length);
    let done = 0;
    while (done < length) {
      const { bytesRead } = await this.handle.read(buffer, done, length - done, Number(offset) + done);
      if (bytesRead === 0) {
        throw new Error(`read past the end of the file at byte ${Number(offset) + done}`);
      }
      done += bytesRead;
    }
    return buffer;
  }
}

/** A MessageReader per channel id (throws for a channel Foxglove could not decode as ROS 2). */
function channelReaders(reader) {
  const readers = new Map();
  for (const [id, channel] of reader.channelsById) {
    if (channel.messageEncoding !== "cdr") {
      throw new Error(`channel ${channel.topic}: message encoding ${channel.messageEncoding}, not cdr`);
    }
    const schema = reader.schemasById.get(channel.schemaId);
    if (schema === undefined) {
      throw new Error(`channel ${channel.topic}: schema ${channel.schemaId} is missing`);
    }
    if (schema.encoding !== "ros2msg") {
      throw new Error(`channel ${channel.topic}: schema encoding ${schema.encoding}, not ros2msg`);
    }
    const text = new TextDecoder().decode(schema.data);
    let definitions;
    try {
      definitions = parseMessageDefinition(text, { ros2: true });
    } catch (error) {
      throw new Error(`channel ${channel.topic}: schema ${schema.name} does not parse: ${error.message}`);
    }
    readers.set(id, { topic: channel.topic, reader: new MessageReader(definitions) });
  }
  return readers;
}

async function readFile(path, decompressHandlers) {
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle),
      decompressHandlers,
    });
    const readers = channelReaders(reader);
    const topics = {};
    for (const { topic } of readers.values()) {
      topics[topic] = 0;
    }
    let messages = 0;
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      const entry = readers.get(message.channelId);
      if (entry === undefined) {
        throw new Error(`message on unknown channel ${message.channelId} at log time ${message.logTime}`);
      }
      try {
        entry.reader.readMessage(message.data);
      } catch (error) {
        throw new Error(`${entry.topic}: message at log time ${message.logTime} does not decode: ${error.message}`);
      }
      topics[entry.topic] += 1;
      messages += 1;
    }
    let metadata = 0;
    for await (const _record of reader.readMetadata()) {
      metadata += 1;
    }
    let attachments = 0;
    for await (const _record of reader.readAttachments({ validateCrcs: true })) {
      attachments += 1;
    }
    return { file: path, ok: true, messages, topics, metadata, attachments };
  } finally {
    await handle.close();
  }
}

async function main(paths) {
  if (paths.length === 0) {
    process.stderr.write("usage: node read_mcap.mjs FILE.mcap...\n");
    return 2;
  }
  const decompressHandlers = await loadDecompressHandlers();
  let status = 0;
  for (const path of paths) {
    let result;
    try {
      result = await readFile(path, decompressHandlers);
    } catch (error) {
      result = { file: path, ok: false, error: String(error?.message ?? error) };
      status = 1;
    }
    process.stdout.write(JSON.stringify(result) + "\n");
  }
  return status;
}

process.exitCode = await main(process.argv.slice(2));
