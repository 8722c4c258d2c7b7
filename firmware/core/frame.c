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
    /* Four bytes a step (crc_tables.h): the register's two bytes fold into the first two of
     * the message, and the four bytes go through their tables independently, instead of
     * through four dependent byte steps. */
    const uint16_t *const t0 = ixi_crc_tables[0], *const t1 = ixi_crc_tables[1];
    const uint16_t *const t2 = ixi_crc_tables[2], *const t3 = ixi_crc_tables[3];
    uint32_t crc = 0xFFFFu;
    size_t words = length >> 2, rest = length & 3u;
    for (; words > 0; --words) {
        const uint32_t high = (crc >> 8) ^ data[0], low = (crc & 0xFFu) ^ data[1];
        crc = (uint32_t)t3[high] ^ t2[low] ^ t1[data[2]] ^ t0[data[3]];
        data += 4;
    }
    /* 32 bits wide: the bits above 16 are never read (the index takes bits 8-15). */
    for (; rest > 0; --rest) {
        crc = (crc << 8) ^ t0[((crc >> 8) ^ *data++) & 0xFFu];
    }
    return (uint16_t)crc;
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

size_t ixi_decoder_take(ixi_decoder *decoder, const uint8_t *data, size_t length)
{
    const uint8_t *p = data;
    const uint8_t *const end = data + length;
    if (!decoder->overflowed) {
        uint8_t *out = decoder->buffer + decoder->length;
        const size_t room = (size_t)IXI_MAX_ENCODED - decoder->length;
        const size_t span = length < room ? length : room;
        /* newlib's memchr and memcpy go a word at a time */
        const uint8_t *const zero = (const uint8_t *)memchr(p, 0, span);
        const size_t taken = zero ? (size_t)(zero - p) : span;
        memcpy(out, p, taken);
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
