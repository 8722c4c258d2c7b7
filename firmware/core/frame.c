/*
 * Framing: CRC-16/CCITT-FALSE, COBS, and the stream decoder with its 205-byte bound.
 *
 * A receiver resynchronises at the next 0x00 after any error: everything between two
 * delimiters is one frame, decoded whole or refused whole. Python reference:
 * studio/robot/protocol.py (crc16, FrameDecoder.split, decode_frame).
 */
#include "protocol.h"

#include <string.h>

#include "crc_tables.h"

uint16_t ixi_crc16(const uint8_t *data, size_t length)
{
    /* Four bytes a step (crc_tables.h), the register kept byte-swapped: its first byte (the
     * high one of the CRC) is then the word's first, and one XOR folds it into the message;
     * the four bytes go through their tables independently. */
    const uint16_t *const t0 = ixi_crc_tables[0], *const t1 = ixi_crc_tables[1];
    const uint16_t *const t2 = ixi_crc_tables[2], *const t3 = ixi_crc_tables[3];
    uint32_t crc = 0xFFFFu;
    size_t words = length >> 2, rest = length & 3u;
    for (; words > 0; --words) {
        /* the four bytes as a little-endian word, in any host's byte order */
        const uint32_t x = ((uint32_t)data[0] | (uint32_t)data[1] << 8 |
                            (uint32_t)data[2] << 16 | (uint32_t)data[3] << 24) ^ crc;
        crc = (uint32_t)t3[x & 0xFFu] ^ t2[(x >> 8) & 0xFFu] ^ t1[(x >> 16) & 0xFFu] ^ t0[x >> 24];
        data += 4;
    }
    for (; rest > 0; --rest) {
        crc = (crc >> 8) ^ t0[(crc ^ *data++) & 0xFFu];
    }
    return (uint16_t)(((crc & 0xFFu) << 8) | (crc >> 8));
}

size_t ixi_cobs_encode(const uint8_t *data, size_t length, uint8_t *out)
{
    const uint8_t *const end = data + length;
    uint8_t *code_at = out; /* the current block's code byte: the distance to the next one */
    uint8_t *o = out + 1;
    while (data < end) {
        const uint8_t byte = *data++;
        if (byte == 0) {
            *code_at = (uint8_t)(o - code_at);
            code_at = o++;
        } else {
            *o++ = byte;
            /* A full block of 254: close it, unless the data ends here (as `cobs` does). */
            if (o - code_at == 0xFF && data < end) {
                *code_at = 0xFFu;
                code_at = o++;
            }
        }
    }
    *code_at = (uint8_t)(o - code_at);
    return (size_t)(o - out);
}

int ixi_cobs_decode(const uint8_t *data, size_t length, uint8_t *out)
{
    /* A zero anywhere is a delimiter inside the frame. */
    if (memchr(data, 0, length) != NULL) {
        return -1;
    }
    return ixi_cobs_decode_delimited(data, length, out);
}

int ixi_cobs_decode_delimited(const uint8_t *data, size_t length, uint8_t *out)
{
    const uint8_t *in = data;
    const uint8_t *const end = data + length;
    uint8_t *o = out;
    if (length == 0) {
        return 0;
    }
    for (;;) {
        /* no zero in the input: a code byte is never 0, and a block is copied whole */
        const size_t code = *in++;
        if (code - 1 > (size_t)(end - in)) {
            return -1; /* not enough input bytes for the block's length code */
        }
        memcpy(o, in, code - 1);
        o += code - 1;
        in += code - 1;
        if (in >= end) {
            break;
        }
        if (code < 0xFFu) {
            *o++ = 0;
        }
    }
    return (int)(o - out);
}

void ixi_decoder_reset(ixi_decoder *decoder)
{
    decoder->length = 0;
    decoder->overflowed = 0;
}

/* Copy `in` to `out` up to its first zero byte or `length` bytes, whichever comes first;
 * returns the bytes copied. A word at a time while no byte of it is zero (the test is exact:
 * (w - 0x01010101) & ~w & 0x80808080 is nonzero exactly when some byte of w is). */
static size_t copy_to_zero(uint8_t *out, const uint8_t *in, size_t length)
{
    size_t n = 0;
    while (length - n >= 4) {
        uint32_t w; /* the bytes' order in it does not matter: they are tested and stored */
        memcpy(&w, in + n, 4);
        if ((w - 0x01010101u) & ~w & 0x80808080u) {
            break;
        }
        memcpy(out + n, &w, 4);
        n += 4;
    }
    while (n < length && in[n] != 0) {
        out[n] = in[n];
        ++n;
    }
    return n;
}

size_t ixi_decoder_take(ixi_decoder *decoder, const uint8_t *data, size_t length)
{
    const uint8_t *p = data;
    const uint8_t *const end = data + length;
    if (!decoder->overflowed) {
        uint8_t *out = decoder->buffer + decoder->length;
        const size_t room = (size_t)IXI_MAX_ENCODED - decoder->length;
        const size_t span = length < room ? length : room;
        const size_t taken = copy_to_zero(out, p, span);
        p += taken;
        decoder->length = (uint16_t)(decoder->length + taken);
        if (p == end || *p == 0) {
            return (size_t)(p - data);
        }
        /* A byte past the bound: the frame is oversize, the rest of it dropped. */
        decoder->overflowed = 1;
        decoder->length = 0;
        ++p;
    }
    while (p < end && *p != 0) {
        ++p;
    }
    return (size_t)(p - data);
}

int ixi_decoder_push(ixi_decoder *decoder, uint8_t byte, ixi_decoded *decoded,
                     ixi_message *message)
{
    if (byte != 0) {
        if (decoder->overflowed) {
            return 0; /* dropped as it arrives, until the next delimiter */
        }
        if (decoder->length < IXI_MAX_ENCODED) {
            decoder->buffer[decoder->length++] = byte;
        } else {
            decoder->overflowed = 1;
            decoder->length = 0;
        }
        return 0;
    }
    if (decoder->overflowed) {
        /* The oversize run ends here: refused once, like any other bad frame. */
        decoder->overflowed = 0;
        decoder->length = 0;
        decoded->error = IXI_E_OVERSIZE;
        decoded->refused_type = 0;
        return 1;
    }
    if (decoder->length == 0) {
        return 0; /* an empty frame (two delimiters in a row) is skipped */
    }
    *decoded = ixi_decode_delimited(decoder->buffer, decoder->length, message);
    decoder->length = 0;
    return 1;
}
