/* Wire protocol codec (docs/wire-protocol.md); see protocol.h. No heap, no libc. */
#include "protocol.h"

/* CRC-16/CCITT-FALSE, one table lookup per byte (polynomial 0x1021) */
static const uint16_t crc16_table[256] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
    0x1231, 0x0210, 0x3273, 0x2252, 0x52B5, 0x4294, 0x72F7, 0x62D6,
    0x9339, 0x8318, 0xB37B, 0xA35A, 0xD3BD, 0xC39C, 0xF3FF, 0xE3DE,
    0x2462, 0x3443, 0x0420, 0x1401, 0x64E6, 0x74C7, 0x44A4, 0x5485,
    0xA56A, 0xB54B, 0x8528, 0x9509, 0xE5EE, 0xF5CF, 0xC5AC, 0xD58D,
    0x3653, 0x2672, 0x1611, 0x0630, 0x76D7, 0x66F6, 0x5695, 0x46B4,
    0xB75B, 0xA77A, 0x9719, 0x8738, 0xF7DF, 0xE7FE, 0xD79D, 0xC7BC,
    0x48C4, 0x58E5, 0x6886, 0x78A7, 0x0840, 0x1861, 0x2802, 0x3823,
    0xC9CC, 0xD9ED, 0xE98E, 0xF9AF, 0x8948, 0x9969, 0xA90A, 0xB92B,
    0x5AF5, 0x4AD4, 0x7AB7, 0x6A96, 0x1A71, 0x0A50, 0x3A33, 0x2A12,
    0xDBFD, 0xCBDC, 0xFBBF, 0xEB9E, 0x9B79, 0x8B58, 0xBB3B, 0xAB1A,
    0x6CA6, 0x7C87, 0x4CE4, 0x5CC5, 0x2C22, 0x3C03, 0x0C60, 0x1C41,
    0xEDAE, 0xFD8F, 0xCDEC, 0xDDCD, 0xAD2A, 0xBD0B, 0x8D68, 0x9D49,
    0x7E97, 0x6EB6, 0x5ED5, 0x4EF4, 0x3E13, 0x2E32, 0x1E51, 0x0E70,
    0xFF9F, 0xEFBE, 0xDFDD, 0xCFFC, 0xBF1B, 0xAF3A, 0x9F59, 0x8F78,
    0x9188, 0x81A9, 0xB1CA, 0xA1EB, 0xD10C, 0xC12D, 0xF14E, 0xE16F,
    0x1080, 0x00A1, 0x30C2, 0x20E3, 0x5004, 0x4025, 0x7046, 0x6067,
    0x83B9, 0x9398, 0xA3FB, 0xB3DA, 0xC33D, 0xD31C, 0xE37F, 0xF35E,
    0x02B1, 0x1290, 0x22F3, 0x32D2, 0x4235, 0x5214, 0x6277, 0x7256,
    0xB5EA, 0xA5CB, 0x95A8, 0x8589, 0xF56E, 0xE54F, 0xD52C, 0xC50D,
    0x34E2, 0x24C3, 0x14A0, 0x0481, 0x7466, 0x6447, 0x5424, 0x4405,
    0xA7DB, 0xB7FA, 0x8799, 0x97B8, 0xE75F, 0xF77E, 0xC71D, 0xD73C,
    0x26D3, 0x36F2, 0x0691, 0x16B0, 0x6657, 0x7676, 0x4615, 0x5634,
    0xD94C, 0xC96D, 0xF90E, 0xE92F, 0x99C8, 0x89E9, 0xB98A, 0xA9AB,
    0x5844, 0x4865, 0x7806, 0x6827, 0x18C0, 0x08E1, 0x3882, 0x28A3,
    0xCB7D, 0xDB5C, 0xEB3F, 0xFB1E, 0x8BF9, 0x9BD8, 0xABBB, 0xBB9A,
    0x4A75, 0x5A54, 0x6A37, 0x7A16, 0x0AF1, 0x1AD0, 0x2AB3, 0x3A92,
    0xFD2E, 0xED0F, 0xDD6C, 0xCD4D, 0xBDAA, 0xAD8B, 0x9DE8, 0x8DC9,
    0x7C26, 0x6C07, 0x5C64, 0x4C45, 0x3CA2, 0x2C83, 0x1CE0, 0x0CC1,
    0xEF1F, 0xFF3E, 0xCF5D, 0xDF7C, 0xAF9B, 0xBFBA, 0x8FD9, 0x9FF8,
    0x6E17, 0x7E36, 0x4E55, 0x5E74, 0x2E93, 0x3EB2, 0x0ED1, 0x1EF0,
};

uint16_t am_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < n; i++)
        crc = (uint16_t)((crc << 8) ^ crc16_table[((crc >> 8) ^ data[i]) & 0xFFu]);
    return crc;
}

uint32_t am_crc32(const uint8_t *data, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= data[i];
        for (int k = 0; k < 8; k++)
            crc = (crc & 1u) ? (crc >> 1) ^ 0xEDB88320u : crc >> 1;
    }
    return crc ^ 0xFFFFFFFFu;
}

size_t am_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

long am_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    size_t i = 0, o = 0;
    while (i < n) {
        uint8_t code = in[i++];
        if (code == 0)
            return -1;
        for (uint8_t k = 1; k < code; k++) {
            if (i >= n || in[i] == 0 || o >= cap)
                return -1;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < n) {
            if (o >= cap)
                return -1;
            out[o++] = 0;
        }
    }
    return (long)o;
}

size_t am_frame_encode(uint8_t type, uint32_t seq, const uint8_t *payload, size_t plen, uint8_t *wire,
                       size_t cap)
{
    uint8_t raw[AM_RAW_MAX];
    if (plen > AM_PAYLOAD_MAX)
        return 0;
    size_t n = AM_HEADER_LEN + plen + AM_CRC_LEN;
    if (cap < n + n / 254 + 2)
        return 0;
    raw[0] = type;
    am_put_u32(raw + 1, seq);
    for (size_t i = 0; i < plen; i++)
        raw[AM_HEADER_LEN + i] = payload[i];
    am_put_u16(raw + AM_HEADER_LEN + plen, am_crc16(raw, AM_HEADER_LEN + plen));
    size_t w = am_cobs_encode(raw, n, wire);
    wire[w++] = 0;
    return w;
}

int am_frame_decode(const uint8_t *cobs, size_t n, uint8_t *scratch, uint8_t *type, uint32_t *seq,
                    const uint8_t **payload, size_t *plen)
{
    long m = am_cobs_decode(cobs, n, scratch, AM_RAW_MAX);
    if (m < (long)(AM_HEADER_LEN + AM_CRC_LEN))
        return AM_E_FRAMING;
    size_t body = (size_t)m - AM_CRC_LEN;
    if (am_crc16(scratch, body) != am_get_u16(scratch + body))
        return AM_E_CRC;
    *type = scratch[0];
    *seq = am_get_u32(scratch + 1);
    *payload = scratch + AM_HEADER_LEN;
    *plen = body - AM_HEADER_LEN;
    return AM_E_OK;
}

void am_rx_init(am_rx *r)
{
    r->n = 0;
    r->overflow = 0;
}

int am_rx_push(am_rx *r, uint8_t byte)
{
    if (byte == 0) {
        int was_overflow = r->overflow;
        size_t n = r->n;
        r->overflow = 0;
        if (was_overflow) {
            r->n = 0;
            return -1;
        }
        return n > 0 ? 1 : 0; /* caller consumes buf[0..n) and then sets r->n = 0 */
    }
    if (r->overflow)
        return 0;
    if (r->n >= AM_WIRE_MAX) {
        r->overflow = 1;
        r->n = 0;
        return 0;
    }
    r->buf[r->n++] = byte;
    return 0;
}

void am_put_f64(uint8_t *b, double v)
{
    uint64_t u;
    __builtin_memcpy(&u, &v, 8);
    for (int i = 0; i < 8; i++)
        b[i] = (uint8_t)(u >> (8 * i));
}

double am_get_f64(const uint8_t *b)
{
    uint64_t u = 0;
    for (int i = 0; i < 8; i++)
        u |= (uint64_t)b[i] << (8 * i);
    double v;
    __builtin_memcpy(&v, &u, 8);
    return v;
}

void am_encode_exchange(const am_exchange *x, uint8_t *b)
{
    am_put_f64(b, x->target_pa);
    am_put_f64(b + 8, x->measured_pa);
    am_put_f64(b + 16, x->excitation_v);
    am_put_f64(b + 24, x->ceiling_v);
}

void am_decode_exchange(const uint8_t *b, am_exchange *x)
{
    x->target_pa = am_get_f64(b);
    x->measured_pa = am_get_f64(b + 8);
    x->excitation_v = am_get_f64(b + 16);
    x->ceiling_v = am_get_f64(b + 24);
}

void am_encode_exchange_reply(const am_exchange_reply *r, uint8_t *b)
{
    am_put_f64(b, r->command_v);
    am_put_f64(b + 8, r->k_hat);
    am_put_f64(b + 16, r->ki);
    am_put_u16(b + 24, r->status);
    b[26] = r->fault;
}

void am_decode_exchange_reply(const uint8_t *b, am_exchange_reply *r)
{
    r->command_v = am_get_f64(b);
    r->k_hat = am_get_f64(b + 8);
    r->ki = am_get_f64(b + 16);
    r->status = am_get_u16(b + 24);
    r->fault = b[26];
}

void am_encode_banner(const am_banner *x, uint8_t *b)
{
    am_put_u16(b, x->protocol_version);
    b[2] = x->fw_major;
    b[3] = x->fw_minor;
    b[4] = x->fw_patch;
    b[5] = 0;
    for (int i = 0; i < AM_BUILD_ID_LEN; i++)
        b[6 + i] = (uint8_t)x->build_id[i];
    for (int i = 0; i < AM_BOARD_LEN; i++)
        b[6 + AM_BUILD_ID_LEN + i] = (uint8_t)x->board[i];
    uint8_t *t = b + 6 + AM_BUILD_ID_LEN + AM_BOARD_LEN;
    am_put_u16(t, x->max_payload);
    t[2] = x->n_law;
    t[3] = x->n_safety;
}

void am_decode_banner(const uint8_t *b, am_banner *x)
{
    x->protocol_version = am_get_u16(b);
    x->fw_major = b[2];
    x->fw_minor = b[3];
    x->fw_patch = b[4];
    for (int i = 0; i < AM_BUILD_ID_LEN; i++)
        x->build_id[i] = (char)b[6 + i];
    for (int i = 0; i < AM_BOARD_LEN; i++)
        x->board[i] = (char)b[6 + AM_BUILD_ID_LEN + i];
    const uint8_t *t = b + 6 + AM_BUILD_ID_LEN + AM_BOARD_LEN;
    x->max_payload = am_get_u16(t);
    x->n_law = t[2];
    x->n_safety = t[3];
}

#define AM_N_SETTINGS (AM_SETTINGS_N_LAW + AM_SETTINGS_N_SAFETY)

void am_encode_settings(const double *law, const double *safety, uint8_t *b)
{
    b[0] = AM_SETTINGS_N_LAW;
    b[1] = AM_SETTINGS_N_SAFETY;
    b[2] = b[3] = 0;
    for (int i = 0; i < AM_SETTINGS_N_LAW; i++)
        am_put_f64(b + 4 + 8 * i, law[i]);
    for (int i = 0; i < AM_SETTINGS_N_SAFETY; i++)
        am_put_f64(b + 4 + 8 * (AM_SETTINGS_N_LAW + i), safety[i]);
    am_put_u32(b + 4 + 8 * AM_N_SETTINGS, am_crc32(b + 4, 8 * AM_N_SETTINGS));
}

int am_decode_settings(const uint8_t *b, double *law, double *safety, uint32_t *hash)
{
    *hash = 0;
    if (b[0] != AM_SETTINGS_N_LAW || b[1] != AM_SETTINGS_N_SAFETY)
        return AM_E_LENGTH;
    *hash = am_crc32(b + 4, 8 * AM_N_SETTINGS);
    for (int i = 0; i < AM_SETTINGS_N_LAW; i++)
        law[i] = am_get_f64(b + 4 + 8 * i);
    for (int i = 0; i < AM_SETTINGS_N_SAFETY; i++)
        safety[i] = am_get_f64(b + 4 + 8 * (AM_SETTINGS_N_LAW + i));
    return *hash == am_get_u32(b + 4 + 8 * AM_N_SETTINGS) ? AM_E_OK : AM_E_SETTINGS_HASH;
}
