/*
 * Framing: CRC-16/CCITT-FALSE, COBS, and the stream decoder with its 205-byte bound.
 *
 * A receiver resynchronises at the next 0x00 after any error: everything between two
 * delimiters is one frame, decoded whole or refused whole. Python reference:
 * studio/robot/protocol.py (crc16, FrameDecoder.split, decode_frame).
 */
#include "protocol.h"

#include <string.h>

/* CRC-16/CCITT-FALSE one byte at a time: the table of the polynomial 0x1021. */
static const uint16_t crc_table[256] = {
    0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
    0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
    0x1231u, 0x0210u, 0x3273u, 0x2252u, 0x52B5u, 0x4294u, 0x72F7u, 0x62D6u,
    0x9339u, 0x8318u, 0xB37Bu, 0xA35Au, 0xD3BDu, 0xC39Cu, 0xF3FFu, 0xE3DEu,
    0x2462u, 0x3443u, 0x0420u, 0x1401u, 0x64E6u, 0x74C7u, 0x44A4u, 0x5485u,
    0xA56Au, 0xB54Bu, 0x8528u, 0x9509u, 0xE5EEu, 0xF5CFu, 0xC5ACu, 0xD58Du,
    0x3653u, 0x2672u, 0x1611u, 0x0630u, 0x76D7u, 0x66F6u, 0x5695u, 0x46B4u,
    0xB75Bu, 0xA77Au, 0x9719u, 0x8738u, 0xF7DFu, 0xE7FEu, 0xD79Du, 0xC7BCu,
    0x48C4u, 0x58E5u, 0x6886u, 0x78A7u, 0x0840u, 0x1861u, 0x2802u, 0x3823u,
    0xC9CCu, 0xD9EDu, 0xE98Eu, 0xF9AFu, 0x8948u, 0x9969u, 0xA90Au, 0xB92Bu,
    0x5AF5u, 0x4AD4u, 0x7AB7u, 0x6A96u, 0x1A71u, 0x0A50u, 0x3A33u, 0x2A12u,
    0xDBFDu, 0xCBDCu, 0xFBBFu, 0xEB9Eu, 0x9B79u, 0x8B58u, 0xBB3Bu, 0xAB1Au,
    0x6CA6u, 0x7C87u, 0x4CE4u, 0x5CC5u, 0x2C22u, 0x3C03u, 0x0C60u, 0x1C41u,
    0xEDAEu, 0xFD8Fu, 0xCDECu, 0xDDCDu, 0xAD2Au, 0xBD0Bu, 0x8D68u, 0x9D49u,
    0x7E97u, 0x6EB6u, 0x5ED5u, 0x4EF4u, 0x3E13u, 0x2E32u, 0x1E51u, 0x0E70u,
    0xFF9Fu, 0xEFBEu, 0xDFDDu, 0xCFFCu, 0xBF1Bu, 0xAF3Au, 0x9F59u, 0x8F78u,
    0x9188u, 0x81A9u, 0xB1CAu, 0xA1EBu, 0xD10Cu, 0xC12Du, 0xF14Eu, 0xE16Fu,
    0x1080u, 0x00A1u, 0x30C2u, 0x20E3u, 0x5004u, 0x4025u, 0x7046u, 0x6067u,
    0x83B9u, 0x9398u, 0xA3FBu, 0xB3DAu, 0xC33Du, 0xD31Cu, 0xE37Fu, 0xF35Eu,
    0x02B1u, 0x1290u, 0x22F3u, 0x32D2u, 0x4235u, 0x5214u, 0x6277u, 0x7256u,
    0xB5EAu, 0xA5CBu, 0x95A8u, 0x8589u, 0xF56Eu, 0xE54Fu, 0xD52Cu, 0xC50Du,
    0x34E2u, 0x24C3u, 0x14A0u, 0x0481u, 0x7466u, 0x6447u, 0x5424u, 0x4405u,
    0xA7DBu, 0xB7FAu, 0x8799u, 0x97B8u, 0xE75Fu, 0xF77Eu, 0xC71Du, 0xD73Cu,
    0x26D3u, 0x36F2u, 0x0691u, 0x16B0u, 0x6657u, 0x7676u, 0x4615u, 0x5634u,
    0xD94Cu, 0xC96Du, 0xF90Eu, 0xE92Fu, 0x99C8u, 0x89E9u, 0xB98Au, 0xA9ABu,
    0x5844u, 0x4865u, 0x7806u, 0x6827u, 0x18C0u, 0x08E1u, 0x3882u, 0x28A3u,
    0xCB7Du, 0xDB5Cu, 0xEB3Fu, 0xFB1Eu, 0x8BF9u, 0x9BD8u, 0xABBBu, 0xBB9Au,
    0x4A75u, 0x5A54u, 0x6A37u, 0x7A16u, 0x0AF1u, 0x1AD0u, 0x2AB3u, 0x3A92u,
    0xFD2Eu, 0xED0Fu, 0xDD6Cu, 0xCD4Du, 0xBDAAu, 0xAD8Bu, 0x9DE8u, 0x8DC9u,
    0x7C26u, 0x6C07u, 0x5C64u, 0x4C45u, 0x3CA2u, 0x2C83u, 0x1CE0u, 0x0CC1u,
    0xEF1Fu, 0xFF3Eu, 0xCF5Du, 0xDF7Cu, 0xAF9Bu, 0xBFBAu, 0x8FD9u, 0x9FF8u,
    0x6E17u, 0x7E36u, 0x4E55u, 0x5E74u, 0x2E93u, 0x3EB2u, 0x0ED1u, 0x1EF0u
};

uint16_t ixi_crc16(const uint8_t *data, size_t length)
{
    /* 32 bits wide: the bits above 16 are never read (the index takes bits 8-15), so no
     * truncation a byte. */
    uint32_t crc = 0xFFFFu;
    const uint8_t *const end = data + length;
    while (data < end) {
        crc = (crc << 8) ^ crc_table[((crc >> 8) ^ *data++) & 0xFFu];
    }
    return (uint16_t)crc;
}

size_t ixi_cobs_encode(const uint8_t *data, size_t length, uint8_t *out)
{
    size_t code_at = 0; /* where the current block's code byte goes */
    size_t written = 1;
    uint8_t code = 1;
    size_t i;
    for (i = 0; i < length; ++i) {
        if (data[i] == 0) {
            out[code_at] = code;
            code_at = written++;
            code = 1;
        } else {
            out[written++] = data[i];
            ++code;
            /* A full block of 254: close it, unless the data ends here (as `cobs` does). */
            if (code == 0xFFu && i + 1 < length) {
                out[code_at] = code;
                code_at = written++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return written;
}

int ixi_cobs_decode(const uint8_t *data, size_t length, uint8_t *out)
{
    const uint8_t *in = data;
    const uint8_t *const end = data + length;
    uint8_t *o = out;
    if (length == 0) {
        return 0;
    }
    for (;;) {
        const size_t code = *in++;
        const uint8_t *block_end;
        if (code == 0) {
            return -1;
        }
        if (code - 1 > (size_t)(end - in)) {
            return -1; /* not enough input bytes for the block's length code */
        }
        block_end = in + code - 1;
        while (in < block_end) {
            const uint8_t byte = *in++;
            if (byte == 0) {
                return -1;
            }
            *o++ = byte;
        }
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
    *decoded = ixi_decode(decoder->buffer, decoder->length, message);
    decoder->length = 0;
    return 1;
}
