// Decode every message of MCAP files the way Foxglove does, and print what came out as JSON.
//
// Usage: node decode.mjs FILE.mcap...
//
// The libraries are the ones Foxglove opens a local MCAP file with: @mcap/core's indexed
// reader, @mcap/support's decompression (zstd, lz4), @foxglove/rosmsg's parser of ros2msg
// schemas and @foxglove/rosmsg2-serialization's CDR reader, called as Foxglove's
// mcap-support parseChannel calls them for a `cdr` channel with a `ros2msg` schema.
//
// Output, one JSON document on stdout:
//   {"files": [{"path", "profile", "topics": {TOPIC: {"type", "schema_encoding",
//     "message_encoding", "count", "error", "trailing", "trailing_max"}}, "messages": {TOPIC: [{"log_time",
//     "publish_time", "message"}, ...]}}]}
// "error" is the first failure to parse the schema or to decode a message of the topic
// (null when there is none); "trailing" counts messages whose decoding left bytes unread
// and "trailing_max" is the most bytes one left (CDR pads a message to 4 bytes).
// Integers beyond 2^53 are written as strings; typed arrays as plain arrays.
// The exit status is 1 when any topic has an error, 2 on bad usage or an unreadable file.

import { readFile } from 'node:fs/promises';

import { parse as parseRosmsg } from '@foxglove/rosmsg';
import { MessageReader } from '@foxglove/rosmsg2-serialization';
import { McapIndexedReader } from '@mcap/core';
import { loadDecompressHandlers } from '@mcap/support';

const textDecoder = new TextDecoder();

function bufferReadable(buffer) {
  return {
    size: async () => BigInt(buffer.byteLength),
    read: async (offset, length) =>
      buffer.subarray(Number(offset), Number(offset + length)),
  };
}

// Foxglove's parseChannel for ros2msg: parse the whole schema text (the root type and every
// `MSG:` section), then one reader for the root type.
function channelDecoder(channel) {
  if (channel.messageEncoding !== 'cdr') {
    throw new Error(`message encoding ${channel.messageEncoding}, not cdr`);
  }
  const schema = channel.schema;
  if (schema == null || schema.encoding !== 'ros2msg') {
    throw new Error(`schema encoding ${schema?.encoding}, not ros2msg`);
  }
  const definitions = parseRosmsg(textDecoder.decode(schema.data), { ros2: true });
  return new MessageReader(definitions);
}

function plain(key, value) {
  if (typeof value === 'bigint') {
    return Number.isSafeInteger(Number(value)) ? Number(value) : value.toString();
  }
  if (ArrayBuffer.isView(value)) {
    return Array.from(value, (item) => (typeof item === 'bigint' ? plain('', item) : item));
  }
  return value;
}

async function decodeFile(path, decompressHandlers) {
  const buffer = new Uint8Array(await readFile(path));
  const reader = await McapIndexedReader.Initialize({
    readable: bufferReadable(buffer), decompressHandlers,
  });
  const topics = {};
  const messages = {};
  const decoders = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    const topic = {
      type: schema?.name ?? null, schema_encoding: schema?.encoding ?? null,
      message_encoding: channel.messageEncoding, count: 0, error: null, trailing: 0,
      trailing_max: 0,
    };
    topics[channel.topic] = topic;
    messages[channel.topic] = [];
    try {
      decoders.set(id, channelDecoder({ ...channel, schema }));
    } catch (error) {
      topic.error = `schema: ${error.message}`;
    }
  }
  for await (const record of reader.readMessages()) {
    const channel = reader.channelsById.get(record.channelId);
    const topic = topics[channel.topic];
    const decoder = decoders.get(record.channelId);
    if (decoder === undefined) {
      continue;
    }
    try {
      const message = decoder.readMessage(record.data);
      if (decoder.lastReadHadTrailingBytes()) {
        topic.trailing += 1;
        topic.trailing_max = Math.max(
          topic.trailing_max, record.data.byteLength - decoder.lastReadByteLength());
      }
      topic.count += 1;
      messages[channel.topic].push({
        log_time: record.logTime, publish_time: record.publishTime, message,
      });
    } catch (error) {
      topic.error ??= `message at log time ${record.logTime}: ${error.message}`;
    }
  }
  return { path, profile: reader.header.profile, topics, messages };
}

async function main(paths) {
  if (paths.length === 0) {
    process.stderr.write('usage: node decode.mjs FILE.mcap...\n');
    return 2;
  }
  const decompressHandlers = await loadDecompressHandlers();
  const files = [];
  for (const path of paths) {
    try {
      files.push(await decodeFile(path, decompressHandlers));
    } catch (error) {
      process.stderr.write(`${path}: ${error.message}\n`);
      return 2;
    }
  }
  process.stdout.write(JSON.stringify({ files }, plain) + '\n');
  const failed = files.some((file) => Object.values(file.topics).some((t) => t.error));
  return failed ? 1 : 0;
}

process.exitCode = await main(process.argv.slice(2));
