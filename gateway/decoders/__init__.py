"""Sans-I/O decoders: `feed(bytes)` returns what the bytes completed; no I/O inside."""
