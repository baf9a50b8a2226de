/* Wire protocol codec (docs/wire-protocol.md); see protocol.h. No heap, no libc. */
#include "protocol.h"

uint16_t am_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = 0xFFFF;
    for (size_t i = 0; i < n; i++) {
        crc ^= (uint16_t)(data[i] << 8);
        for (int k = 0; k < 8; k++)
            crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
    }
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
