/* Wire protocol between the host and the firmware (docs/wire-protocol.md).
 *
 * A frame on the wire is COBS(raw) followed by one 0x00 delimiter, where
 *     raw = type (u8) | seq (u32) | payload (0..AM_PAYLOAD_MAX bytes) | crc16 (u16)
 * little-endian, CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout)
 * over type, seq and payload. Replies set bit 7 of the request's type and echo its seq.
 */
#ifndef AM_PROTOCOL_H
#define AM_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "wire_gen.h" /* version, sizes, frame types, error codes, payload layouts and codecs */

/* checksums */
uint16_t am_crc16(const uint8_t *data, size_t n);
uint32_t am_crc32(const uint8_t *data, size_t n); /* zlib.crc32 */

/* COBS: encode n bytes (no zero appended); out needs n + n/254 + 1 bytes. */
size_t am_cobs_encode(const uint8_t *in, size_t n, uint8_t *out);
/* decode; returns the decoded length, or -1 if invalid (a zero inside, a code past the end). */
long am_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap);

/* Frame encode: returns the wire length including the 0x00 delimiter, 0 if cap is too small. */
size_t am_frame_encode(uint8_t type, uint32_t seq, const uint8_t *payload, size_t plen, uint8_t *wire,
                       size_t cap);
/* Frame decode of one COBS block (without its delimiter). Returns AM_E_OK, AM_E_FRAMING or AM_E_CRC;
 * *payload points into scratch (needs AM_RAW_MAX bytes). */
int am_frame_decode(const uint8_t *cobs, size_t n, uint8_t *scratch, uint8_t *type, uint32_t *seq,
                    const uint8_t **payload, size_t *plen);

/* Byte-at-a-time receiver: returns 1 when a delimiter ended a non-empty block (in r->buf[0..r->n)),
 * -1 when a block overflowed (it is dropped up to the next delimiter), 0 otherwise. */
typedef struct {
    uint8_t buf[AM_WIRE_MAX];
    size_t n;
    int overflow;
} am_rx;
void am_rx_init(am_rx *r);
int am_rx_push(am_rx *r, uint8_t byte);

/* little-endian field helpers */
static inline void am_put_u16(uint8_t *b, uint16_t v) { b[0] = (uint8_t)v; b[1] = (uint8_t)(v >> 8); }
static inline void am_put_u32(uint8_t *b, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        b[i] = (uint8_t)(v >> (8 * i));
}
static inline uint16_t am_get_u16(const uint8_t *b) { return (uint16_t)(b[0] | (b[1] << 8)); }
static inline uint32_t am_get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}
void am_put_f64(uint8_t *b, double v);
double am_get_f64(const uint8_t *b);
void am_put_f32(uint8_t *b, float v);
float am_get_f32(const uint8_t *b);

/* settings: law[AM_SETTINGS_N_LAW], safety[AM_SETTINGS_N_SAFETY]; encode computes and appends the CRC-32 of the parameter bytes */
void am_encode_settings(const double *law, const double *safety, uint8_t *b);
/* decode: returns AM_E_OK, AM_E_LENGTH (counts differ) or AM_E_SETTINGS_HASH; *hash = the CRC-32 computed */
int am_decode_settings(const uint8_t *b, double *law, double *safety, uint32_t *hash);

#endif
