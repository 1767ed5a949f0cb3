"""Counts what the complete chunks of an MCAP file hold, read with the `mcap` package's stream
reader, which stops at the first record cut short: what a recovery must get back.

Usage: python complete_chunks.py FILE.mcap   (prints {"chunks": N, "messages": M})
"""

import json
import sys

from mcap.exceptions import McapError
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk


def main() -> None:
    chunks = messages = 0
    with open(sys.argv[1], "rb") as f:
        try:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)
                    chunks += 1
                    messages += sum(isinstance(r, Message) for r in inner)
                elif isinstance(record, Message):
                    messages += 1
        except (McapError, EOFError, ValueError, OverflowError):
            # The unfinished end of a killed recording: a record cut short, or the length of
            # one that was never written read from the bytes after it (OverflowError).
            pass
    print(json.dumps({"chunks": chunks, "messages": messages}))


if __name__ == "__main__":
    main()
