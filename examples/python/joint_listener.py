#!/usr/bin/python3
"""A third-party subscriber to a TbT bus in Python, through tbt-foxglove's WebSocket (the open
Foxglove ws-protocol): Debian has no Python DDS binding, and this needs only python3-websockets.

    build/services/foxglove/tbt-foxglove &          # the bus on ws://127.0.0.1:8765
    examples/python/joint_listener.py [--url ws://127.0.0.1:8765] [--samples 3] [--timeout 20]

Prints the skin map's size, then joint states and tactile frames by name, decoding the CDR
bytes (plain little-endian XCDR1, as on the bus) itself. Exit 0 once it has printed --samples of
each; 1 if they did not all come within --timeout seconds; 2 on a bad argument.
"""
import argparse
import asyncio
import json
import struct
import sys

import websockets


class Cdr:
    """Reads plain CDR (XCDR1): 4-byte encapsulation header, then fields aligned to their size
    from the end of that header."""

    def __init__(self, data: bytes):
        if len(data) < 4 or data[1] != 0x01:
            raise ValueError("not little-endian plain CDR")
        self.data, self.at = data, 4

    def _take(self, fmt: str, size: int):
        self.at += (-(self.at - 4)) % size  # align
        value = struct.unpack_from("<" + fmt, self.data, self.at)
        self.at += struct.calcsize("<" + fmt)
        return value

    def u32(self) -> int:
        return self._take("I", 4)[0]

    def u64(self) -> int:
        return self._take("Q", 8)[0]

    def string(self) -> str:
        n = self.u32()  # with its NUL
        text = self.data[self.at:self.at + n - 1].decode("utf-8")
        self.at += n
        return text

    def doubles(self) -> list:
        n = self.u32()
        return list(self._take(f"{n}d", 8)) if n else []

    def floats(self) -> list:
        n = self.u32()
        return list(self._take(f"{n}f", 4)) if n else []

    def header(self):
        sec, nanosec = self._take("iI", 4)
        return sec + nanosec * 1e-9, self.string()


async def listen(url: str, samples: int) -> None:
    async with websockets.connect(url, subprotocols=["foxglove.websocket.v1"]) as ws:
        channels = {}  # topic -> channel id, from the server's advertisements
        wanted = ("rt/joint_states", "rt/tbt/tactile", "/tbt/skin_map")
        subscribed = {}  # subscription id -> topic
        names = None
        counts = {"rt/joint_states": 0, "rt/tbt/tactile": 0}
        async for message in ws:
            if isinstance(message, str):
                op = json.loads(message)
                if op.get("op") == "advertise":
                    for c in op["channels"]:
                        channels[c["topic"]] = c["id"]
                    missing = [t for t in wanted if t not in channels]
                    if not missing and not subscribed:
                        subs = [{"id": i + 1, "channelId": channels[t]} for i, t in enumerate(wanted)]
                        subscribed = {i + 1: t for i, t in enumerate(wanted)}
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            if message[0] != 0x01:  # only messageData frames
                continue
            sub, _stamp = struct.unpack_from("<IQ", message, 1)
            payload = message[13:]
            topic = subscribed.get(sub)
            if topic == "/tbt/skin_map" and names is None:
                skin = json.loads(payload)
                names = [s["name"] for s in skin["sensors"]]
                print(f"skin: robot {skin.get('robot', '?')}, {len(names)} patches")
            elif topic == "rt/joint_states" and counts[topic] < samples:
                r = Cdr(payload)
                r.header()
                joint_names = [r.string() for _ in range(r.u32())]
                position = r.doubles()
                print(f"joint_states: {len(joint_names)} joints, "
                      f"{joint_names[0]} = {position[0]:.4f} rad")
                counts[topic] += 1
            elif topic == "rt/tbt/tactile" and names is not None and counts[topic] < samples:
                r = Cdr(payload)
                r.header()
                seq = r.u64()
                pressure = r.floats()
                most = max(range(len(pressure)), key=pressure.__getitem__)
                print(f"tactile: seq {seq}, most pressed {names[most]} at {pressure[most]:.3f}")
                counts[topic] += 1
            if names is not None and min(counts.values()) >= samples:
                return


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default="ws://127.0.0.1:8765")
    p.add_argument("--samples", type=int, default=3)
    p.add_argument("--timeout", type=float, default=20.0)
    a = p.parse_args()
    if a.samples < 1 or not 0 < a.timeout <= 3600:
        p.error("--samples >= 1, 0 < --timeout <= 3600")
    try:
        asyncio.run(asyncio.wait_for(listen(a.url, a.samples), a.timeout))
    except asyncio.TimeoutError:
        print(f"joint_listener: not everything came within {a.timeout:g} s", file=sys.stderr)
        return 1
    except (OSError, websockets.WebSocketException, ValueError) as e:
        print(f"joint_listener: {a.url}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
