"""Readers of the two image formats occupancy maps come in: PGM (Netpbm P2 / P5) and PNG.

Both give a 2-D ``numpy`` array of grey levels scaled to [0, 1] (0 black, 1 white), row 0 at
the top of the picture; :func:`read_image_alpha` gives the opacity beside it. Only the standard
library and numpy are used: a PGM is a header and a block of numbers; a PNG is zlib-compressed
scanlines behind per-row filters (RFC 2083), whose non-interlaced forms are decoded here (every
colour type, bit depths 1–16; colours are averaged to grey, as ROS ``map_server`` does; the
opacity comes from the alpha channel or a ``tRNS`` chunk). What the opacity means is the
caller's (:mod:`planner_core.suites.importers`). Every problem raises :class:`ImageError`
naming the file and what is wrong.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

__all__ = ["ImageError", "read_image", "read_image_alpha", "read_pgm", "read_png", "read_png_alpha"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # PNG colour type -> samples per pixel
_MAX_PIXELS = 64_000_000


class ImageError(ValueError):
    """An image that cannot be read; the message names the file and the problem."""


def read_image(data: bytes, name: str) -> np.ndarray:
    """A PGM or PNG (told apart by their first bytes) as grey levels in [0, 1]."""
    return read_image_alpha(data, name)[0]


def read_image_alpha(data: bytes, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(grey levels, opacity), both in [0, 1]; the opacity is None for an image without
    transparency (every PGM; a PNG without an alpha channel or ``tRNS`` chunk)."""
    if data.startswith(_PNG_SIGNATURE):
        return read_png_alpha(data, name)
    if data[:2] in (b"P2", b"P5"):
        return read_pgm(data, name), None
    raise ImageError(f"{name}: not a PNG or PGM (P2 / P5) image")


def read_pgm(data: bytes, name: str) -> np.ndarray:
    """A binary (P5) or plain (P2) PGM, 8 or 16 bits; ``#`` comments in the header."""
    tokens: list[bytes] = []
    i = 2
    while len(tokens) < 3:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if i < len(data) and data[i : i + 1] == b"#":
            while i < len(data) and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < len(data) and not data[j : j + 1].isspace() and data[j : j + 1] != b"#":
            j += 1
        if j == i:
            raise ImageError(f"{name}: PGM header ends early (needs width, height and maximum value)")
        tokens.append(data[i:j])
        i = j
    try:
        width, height, maxval = (int(t) for t in tokens)
    except ValueError:
        raise ImageError(f"{name}: PGM header {b' '.join(tokens).decode(errors='replace')!r} is not three integers") from None
    if width < 1 or height < 1 or not 0 < maxval < 65536:
        raise ImageError(f"{name}: PGM header: width {width}, height {height}, maximum {maxval} out of range")
    _check_size(width, height, name)
    n = width * height
    if data[:2] == b"P5":
        body = data[i + 1 :]  # exactly one whitespace byte after the maximum value
        size = 2 if maxval > 255 else 1
        if len(body) < n * size:
            have = len(body) // (size * width)
            raise ImageError(f"{name}: pixel data ends in row {have} of {height} (rows {have}-{height - 1} missing)")
        pixels = np.frombuffer(body[: n * size], dtype=">u2" if size == 2 else np.uint8).astype(float)
    else:
        words = data[i:].split()
        if len(words) < n:
            raise ImageError(f"{name}: {n} pixel values expected, {len(words)} found (row {len(words) // width} onwards missing)")
        try:
            pixels = np.array([int(w) for w in words[:n]], dtype=float)
        except ValueError:
            raise ImageError(f"{name}: a pixel value is not an integer") from None
    if pixels.max() > maxval:
        k = int(np.argmax(pixels > maxval))
        raise ImageError(f"{name}: pixel (row {k // width}, column {k % width}) is {int(pixels[k])}, over the maximum {maxval}")
    out: np.ndarray = (pixels / maxval).reshape(height, width)
    return out


def _check_size(width: int, height: int, name: str) -> None:
    if width * height > _MAX_PIXELS:
        raise ImageError(f"{name}: {width} x {height} pixels, over the limit of {_MAX_PIXELS}")


_CRITICAL = (b"IHDR", b"PLTE", b"IDAT", b"IEND")


def read_png(data: bytes, name: str) -> np.ndarray:
    """A non-interlaced PNG as grey levels in [0, 1] (the mean of the colour samples)."""
    return read_png_alpha(data, name)[0]


def read_png_alpha(data: bytes, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """A non-interlaced PNG as (grey levels, opacity) in [0, 1] (:func:`read_image_alpha`)."""
    pos = len(_PNG_SIGNATURE)
    header: tuple[int, ...] | None = None
    palette: np.ndarray | None = None
    trns: bytes | None = None
    idat = bytearray()
    ended = False
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        chunk = data[pos + 8 : pos + 8 + length]
        if len(chunk) < length or pos + 12 + length > len(data):
            raise ImageError(f"{name}: PNG chunk {kind.decode(errors='replace')} is cut short")
        if kind in _CRITICAL:
            # a critical chunk's checksum, as libpng checks it: a damaged header or palette
            # would otherwise be read as some other image
            (crc,) = struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])
            if zlib.crc32(kind + chunk) != crc:
                raise ImageError(f"{name}: PNG chunk {kind.decode(errors='replace')} is damaged (its CRC does not match)")
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk[:13])
        elif kind == b"PLTE":
            palette = np.frombuffer(chunk, dtype=np.uint8).reshape(-1, 3).astype(float)
        elif kind == b"tRNS":
            trns = bytes(chunk)
        elif kind == b"IDAT":
            idat += chunk
        elif kind == b"IEND":
            ended = True
            break
    if header is None:
        raise ImageError(f"{name}: PNG without an IHDR header")
    if not ended:
        raise ImageError(f"{name}: PNG without its IEND chunk (the file is cut short)")
    width, height, depth, colour, _, _, interlace = header
    if colour not in _CHANNELS or depth not in (1, 2, 4, 8, 16) or (colour in (2, 4, 6) and depth < 8):
        raise ImageError(f"{name}: PNG colour type {colour} with bit depth {depth} is not a valid combination")
    if interlace:
        raise ImageError(f"{name}: interlaced PNG is not supported (save it without interlacing)")
    if colour == 3 and palette is None:
        raise ImageError(f"{name}: palette PNG without a PLTE chunk")
    _check_size(width, height, name)
    try:
        raw = zlib.decompress(bytes(idat))
    except zlib.error as e:
        raise ImageError(f"{name}: PNG image data is corrupt ({e})") from None
    channels = _CHANNELS[colour]
    bits = channels * depth
    stride = (width * bits + 7) // 8
    bpp = max(1, bits // 8)  # the filters' byte distance to the pixel on the left
    if len(raw) < height * (stride + 1):
        have = len(raw) // (stride + 1)
        raise ImageError(f"{name}: PNG image data ends in row {have} of {height} (rows {have}-{height - 1} missing)")
    rows = np.zeros((height, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for r in range(height):
        f = raw[r * (stride + 1)]
        line = np.frombuffer(raw, dtype=np.uint8, count=stride, offset=r * (stride + 1) + 1).astype(np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 0xFF
        elif f in (1, 3, 4):
            cur = _unfilter_left(f, line, prev, bpp)
        else:
            raise ImageError(f"{name}: PNG row {r} has an unknown filter type {f}")
        rows[r] = cur
        prev = cur
    # the samples as stored (integers), one row of the picture per row, channels last
    if depth == 16:
        raw_samples = rows.view(">u2").reshape(height, width, channels).astype(np.int64)
    elif depth == 8:
        raw_samples = rows[:, : width * channels].reshape(height, width, channels).astype(np.int64)
    else:
        bitsarr = np.unpackbits(rows, axis=1)[:, : width * depth].reshape(height, width, depth)
        weights = (1 << np.arange(depth - 1, -1, -1)).astype(np.int64)
        raw_samples = (bitsarr.astype(np.int64) @ weights).reshape(height, width, 1)
    top = float((1 << depth) - 1)
    if colour == 3:
        assert palette is not None
        idx = raw_samples[:, :, 0]
        if idx.max() >= len(palette):
            raise ImageError(f"{name}: a palette index is beyond the palette's {len(palette)} colours")
        grey: np.ndarray = palette[idx].mean(axis=2) / 255.0
        if trns is None:
            return grey, None
        # one opacity per palette entry, from the first; entries past the chunk are opaque
        table = np.full(len(palette), 1.0)
        given = np.frombuffer(trns[: len(palette)], dtype=np.uint8) / 255.0
        table[: len(given)] = given
        return grey, table[idx]
    colours = raw_samples[:, :, :3] if channels >= 3 else raw_samples[:, :, :1]
    out: np.ndarray = colours.mean(axis=2) / top
    if colour in (4, 6):  # an alpha channel, the last sample
        alpha: np.ndarray = raw_samples[:, :, -1] / top
        return out, alpha
    if trns is not None:  # colour types 0 and 2: one grey level or colour is transparent
        n = colours.shape[2]
        if len(trns) < 2 * n:
            raise ImageError(f"{name}: PNG tRNS chunk of {len(trns)} bytes, {2 * n} expected")
        key = np.asarray(struct.unpack(f">{n}H", trns[: 2 * n]), dtype=np.int64)
        return out, np.where((colours == key).all(axis=2), 0.0, 1.0)
    return out, None


def _unfilter_left(f: int, line: np.ndarray, prev: np.ndarray, bpp: int) -> np.ndarray:
    """PNG filters Sub (1), Average (3) and Paeth (4): sequential along the row."""
    cur = np.zeros_like(line)
    lv, pv = line.tolist(), prev.tolist()
    out = cur.tolist()
    for i in range(len(lv)):
        a = out[i - bpp] if i >= bpp else 0
        if f == 1:
            out[i] = (lv[i] + a) & 0xFF
        elif f == 3:
            out[i] = (lv[i] + ((a + pv[i]) >> 1)) & 0xFF
        else:
            b = pv[i]
            c = pv[i - bpp] if i >= bpp else 0
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
            out[i] = (lv[i] + pred) & 0xFF
    return np.asarray(out, dtype=np.int32)
