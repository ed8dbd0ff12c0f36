"""LZF decompression (the codec of PCD ``DATA binary_compressed``), in plain Python.

LZF is a byte-oriented LZ77 variant: a control byte below 32 starts a run of ``ctrl + 1``
literal bytes; otherwise its top 3 bits are a match length (7 means "add the next byte") and
its low 5 bits with the next byte are the distance back into the output.
"""

from __future__ import annotations


def lzf_decompress(data: bytes, size: int) -> bytes:
    """Decompress ``data`` into exactly ``size`` bytes; corrupt input raises ValueError."""
    out = bytearray()
    i, n = 0, len(data)
    try:
        while i < n:
            ctrl = data[i]
            i += 1
            if ctrl < 32:
                length = ctrl + 1
                if i + length > n:
                    raise ValueError("literal run past the end of the compressed data")
                out += data[i : i + length]
                i += length
                continue
            length = ctrl >> 5
            if length == 7:
                length += data[i]
                i += 1
            start = len(out) - ((ctrl & 0x1F) << 8) - data[i] - 1
            i += 1
            length += 2
            if start < 0:
                raise ValueError("back reference before the start of the output")
            if start + length <= len(out):
                out += out[start : start + length]
            else:  # the match overlaps the bytes it produces: copy one at a time
                for k in range(length):
                    out.append(out[start + k])
    except IndexError:
        raise ValueError("compressed data ends in the middle of a match") from None
    if len(out) != size:
        raise ValueError(f"decompressed to {len(out)} bytes, expected {size}")
    return bytes(out)
