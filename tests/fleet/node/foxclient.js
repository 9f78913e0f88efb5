// A real client of the Foxglove WebSocket protocol (@foxglove/ws-protocol over the `ws` package):
// subscribes to every channel the server advertises, decodes the JSON messages and prints one JSON
// summary when it has seen the map and seen-cells grids, the routes and ROVERS rovers (body, pose
// and transform each), or when TIMEOUT_S runs out (exit 1).
// usage: node foxclient.js ws://127.0.0.1:PORT ROVERS TIMEOUT_S
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const [url, roversArg, timeoutArg] = process.argv.slice(2);
const wantRovers = Number(roversArg);
const channels = {};
const counts = {};
const grids = {};
const rovers = {};
const poses = {};
const tf = {};
const logs = [];
let routes = [];

// The SDK's server speaks the protocol under its newer name, foxglove.sdk.v1; the client library's is
// foxglove.websocket.v1. Offer both: the server picks the one it speaks.
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL, "foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const subs = new Map();

function summary() {
  return { channels, counts, grids, rovers, poses, tf, logs, routes };
}

function done() {
  return grids["/map/occupancy"] && grids["/seen"] && routes.length > 0 &&
    Object.keys(rovers).length >= wantRovers && Object.keys(poses).length >= wantRovers &&
    Object.keys(tf).length >= wantRovers;
}

function finish(code) {
  process.stdout.write(JSON.stringify(summary()) + "\n");
  client.close();
  process.exit(code);
}

function grid(msg) {
  const data = Buffer.from(msg.data, "base64");
  const values = {};
  for (const v of data) values[v] = (values[v] || 0) + 1;
  return { frame_id: msg.frame_id, column_count: msg.column_count, rows: data.length / msg.row_stride,
           cell_size: msg.cell_size, origin: msg.pose.position, fields: msg.fields, values,
           data: msg.data };
}

client.on("advertise", (list) => {
  for (const ch of list) {
    channels[ch.topic] = { schemaName: ch.schemaName, encoding: ch.encoding, schemaEncoding: ch.schemaEncoding };
    if (process.env.FOXDEBUG) process.stderr.write(`advertise ${ch.id} ${ch.topic}\n`);
    subs.set(client.subscribe(ch.id), ch);
  }
});

client.on("message", ({ subscriptionId, data }) => {
  const ch = subs.get(subscriptionId);
  if (!ch) return;
  const msg = JSON.parse(new TextDecoder().decode(data));
  counts[ch.topic] = (counts[ch.topic] || 0) + 1;
  if (ch.schemaName === "foxglove.Grid") grids[ch.topic] = grid(msg);
  else if (ch.topic === "/scene/rovers") {
    for (const e of msg.entities) rovers[e.id] = { frame_id: e.frame_id, cube: e.cubes[0], text: e.texts[0].text };
  } else if (ch.topic === "/scene/routes") routes = msg.entities.map((e) => e.id);
  else if (ch.schemaName === "foxglove.PoseInFrame") poses[ch.topic] = { frame_id: msg.frame_id, pose: msg.pose };
  else if (ch.schemaName === "foxglove.FrameTransform") tf[msg.child_frame_id] = msg;
  else if (ch.schemaName === "foxglove.Log") logs.push(msg);
  if (done()) finish(0);
});

client.on("error", (err) => { process.stderr.write(`client error: ${err}\n`); });
setTimeout(() => finish(1), Number(timeoutArg) * 1000);
