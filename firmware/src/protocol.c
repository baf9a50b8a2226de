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

/* CRC-32 (zlib's, reflected polynomial 0xEDB88320), one table lookup per byte */
static const uint32_t crc32_table[256] = {
    0x00000000u, 0x77073096u, 0xEE0E612Cu, 0x990951BAu, 0x076DC419u, 0x706AF48Fu,
    0xE963A535u, 0x9E6495A3u, 0x0EDB8832u, 0x79DCB8A4u, 0xE0D5E91Eu, 0x97D2D988u,
    0x09B64C2Bu, 0x7EB17CBDu, 0xE7B82D07u, 0x90BF1D91u, 0x1DB71064u, 0x6AB020F2u,
    0xF3B97148u, 0x84BE41DEu, 0x1ADAD47Du, 0x6DDDE4EBu, 0xF4D4B551u, 0x83D385C7u,
    0x136C9856u, 0x646BA8C0u, 0xFD62F97Au, 0x8A65C9ECu, 0x14015C4Fu, 0x63066CD9u,
    0xFA0F3D63u, 0x8D080DF5u, 0x3B6E20C8u, 0x4C69105Eu, 0xD56041E4u, 0xA2677172u,
    0x3C03E4D1u, 0x4B04D447u, 0xD20D85FDu, 0xA50AB56Bu, 0x35B5A8FAu, 0x42B2986Cu,
    0xDBBBC9D6u, 0xACBCF940u, 0x32D86CE3u, 0x45DF5C75u, 0xDCD60DCFu, 0xABD13D59u,
    0x26D930ACu, 0x51DE003Au, 0xC8D75180u, 0xBFD06116u, 0x21B4F4B5u, 0x56B3C423u,
    0xCFBA9599u, 0xB8BDA50Fu, 0x2802B89Eu, 0x5F058808u, 0xC60CD9B2u, 0xB10BE924u,
    0x2F6F7C87u, 0x58684C11u, 0xC1611DABu, 0xB6662D3Du, 0x76DC4190u, 0x01DB7106u,
    0x98D220BCu, 0xEFD5102Au, 0x71B18589u, 0x06B6B51Fu, 0x9FBFE4A5u, 0xE8B8D433u,
    0x7807C9A2u, 0x0F00F934u, 0x9609A88Eu, 0xE10E9818u, 0x7F6A0DBBu, 0x086D3D2Du,
    0x91646C97u, 0xE6635C01u, 0x6B6B51F4u, 0x1C6C6162u, 0x856530D8u, 0xF262004Eu,
    0x6C0695EDu, 0x1B01A57Bu, 0x8208F4C1u, 0xF50FC457u, 0x65B0D9C6u, 0x12B7E950u,
    0x8BBEB8EAu, 0xFCB9887Cu, 0x62DD1DDFu, 0x15DA2D49u, 0x8CD37CF3u, 0xFBD44C65u,
    0x4DB26158u, 0x3AB551CEu, 0xA3BC0074u, 0xD4BB30E2u, 0x4ADFA541u, 0x3DD895D7u,
    0xA4D1C46Du, 0xD3D6F4FBu, 0x4369E96Au, 0x346ED9FCu, 0xAD678846u, 0xDA60B8D0u,
    0x44042D73u, 0x33031DE5u, 0xAA0A4C5Fu, 0xDD0D7CC9u, 0x5005713Cu, 0x270241AAu,
    0xBE0B1010u, 0xC90C2086u, 0x5768B525u, 0x206F85B3u, 0xB966D409u, 0xCE61E49Fu,
    0x5EDEF90Eu, 0x29D9C998u, 0xB0D09822u, 0xC7D7A8B4u, 0x59B33D17u, 0x2EB40D81u,
    0xB7BD5C3Bu, 0xC0BA6CADu, 0xEDB88320u, 0x9ABFB3B6u, 0x03B6E20Cu, 0x74B1D29Au,
    0xEAD54739u, 0x9DD277AFu, 0x04DB2615u, 0x73DC1683u, 0xE3630B12u, 0x94643B84u,
    0x0D6D6A3Eu, 0x7A6A5AA8u, 0xE40ECF0Bu, 0x9309FF9Du, 0x0A00AE27u, 0x7D079EB1u,
    0xF00F9344u, 0x8708A3D2u, 0x1E01F268u, 0x6906C2FEu, 0xF762575Du, 0x806567CBu,
    0x196C3671u, 0x6E6B06E7u, 0xFED41B76u, 0x89D32BE0u, 0x10DA7A5Au, 0x67DD4ACCu,
    0xF9B9DF6Fu, 0x8EBEEFF9u, 0x17B7BE43u, 0x60B08ED5u, 0xD6D6A3E8u, 0xA1D1937Eu,
    0x38D8C2C4u, 0x4FDFF252u, 0xD1BB67F1u, 0xA6BC5767u, 0x3FB506DDu, 0x48B2364Bu,
    0xD80D2BDAu, 0xAF0A1B4Cu, 0x36034AF6u, 0x41047A60u, 0xDF60EFC3u, 0xA867DF55u,
    0x316E8EEFu, 0x4669BE79u, 0xCB61B38Cu, 0xBC66831Au, 0x256FD2A0u, 0x5268E236u,
    0xCC0C7795u, 0xBB0B4703u, 0x220216B9u, 0x5505262Fu, 0xC5BA3BBEu, 0xB2BD0B28u,
    0x2BB45A92u, 0x5CB36A04u, 0xC2D7FFA7u, 0xB5D0CF31u, 0x2CD99E8Bu, 0x5BDEAE1Du,
    0x9B64C2B0u, 0xEC63F226u, 0x756AA39Cu, 0x026D930Au, 0x9C0906A9u, 0xEB0E363Fu,
    0x72076785u, 0x05005713u, 0x95BF4A82u, 0xE2B87A14u, 0x7BB12BAEu, 0x0CB61B38u,
    0x92D28E9Bu, 0xE5D5BE0Du, 0x7CDCEFB7u, 0x0BDBDF21u, 0x86D3D2D4u, 0xF1D4E242u,
    0x68DDB3F8u, 0x1FDA836Eu, 0x81BE16CDu, 0xF6B9265Bu, 0x6FB077E1u, 0x18B74777u,
    0x88085AE6u, 0xFF0F6A70u, 0x66063BCAu, 0x11010B5Cu, 0x8F659EFFu, 0xF862AE69u,
    0x616BFFD3u, 0x166CCF45u, 0xA00AE278u, 0xD70DD2EEu, 0x4E048354u, 0x3903B3C2u,
    0xA7672661u, 0xD06016F7u, 0x4969474Du, 0x3E6E77DBu, 0xAED16A4Au, 0xD9D65ADCu,
    0x40DF0B66u, 0x37D83BF0u, 0xA9BCAE53u, 0xDEBB9EC5u, 0x47B2CF7Fu, 0x30B5FFE9u,
    0xBDBDF21Cu, 0xCABAC28Au, 0x53B39330u, 0x24B4A3A6u, 0xBAD03605u, 0xCDD70693u,
    0x54DE5729u, 0x23D967BFu, 0xB3667A2Eu, 0xC4614AB8u, 0x5D681B02u, 0x2A6F2B94u,
    0xB40BBE37u, 0xC30C8EA1u, 0x5A05DF1Bu, 0x2D02EF8Du,
};

uint32_t am_crc32(const uint8_t *data, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++)
        crc = (crc >> 8) ^ crc32_table[(crc ^ data[i]) & 0xFFu];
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

void am_put_f32(uint8_t *b, float v)
{
    uint32_t u;
    __builtin_memcpy(&u, &v, 4);
    am_put_u32(b, u);
}

float am_get_f32(const uint8_t *b)
{
    uint32_t u = am_get_u32(b);
    float v;
    __builtin_memcpy(&v, &u, 4);
    return v;
}

/* <wire codecs> generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen */
void am_encode_target_entry(const am_target_entry *x, uint8_t *b)
{
    am_put_f32(b + AM_OFF_TARGET_ENTRY_TARGET_PA, x->target_pa);
    am_put_f32(b + AM_OFF_TARGET_ENTRY_EXCITATION_V, x->excitation_v);
    am_put_f32(b + AM_OFF_TARGET_ENTRY_CEILING_V, x->ceiling_v);
}

void am_decode_target_entry(const uint8_t *b, am_target_entry *x)
{
    x->target_pa = am_get_f32(b + AM_OFF_TARGET_ENTRY_TARGET_PA);
    x->excitation_v = am_get_f32(b + AM_OFF_TARGET_ENTRY_EXCITATION_V);
    x->ceiling_v = am_get_f32(b + AM_OFF_TARGET_ENTRY_CEILING_V);
}

void am_encode_telemetry_sample(const am_telemetry_sample *x, uint8_t *b)
{
    am_put_f32(b + AM_OFF_TELEMETRY_SAMPLE_TARGET_PA, x->target_pa);
    am_put_f32(b + AM_OFF_TELEMETRY_SAMPLE_MEASURED_PA, x->measured_pa);
    am_put_f32(b + AM_OFF_TELEMETRY_SAMPLE_COMMAND_V, x->command_v);
    am_put_f32(b + AM_OFF_TELEMETRY_SAMPLE_K_HAT, x->k_hat);
    am_put_f32(b + AM_OFF_TELEMETRY_SAMPLE_KI, x->ki);
    am_put_u16(b + AM_OFF_TELEMETRY_SAMPLE_STATUS, x->status);
    b[AM_OFF_TELEMETRY_SAMPLE_FAULT] = x->fault;
}

void am_decode_telemetry_sample(const uint8_t *b, am_telemetry_sample *x)
{
    x->target_pa = am_get_f32(b + AM_OFF_TELEMETRY_SAMPLE_TARGET_PA);
    x->measured_pa = am_get_f32(b + AM_OFF_TELEMETRY_SAMPLE_MEASURED_PA);
    x->command_v = am_get_f32(b + AM_OFF_TELEMETRY_SAMPLE_COMMAND_V);
    x->k_hat = am_get_f32(b + AM_OFF_TELEMETRY_SAMPLE_K_HAT);
    x->ki = am_get_f32(b + AM_OFF_TELEMETRY_SAMPLE_KI);
    x->status = am_get_u16(b + AM_OFF_TELEMETRY_SAMPLE_STATUS);
    x->fault = b[AM_OFF_TELEMETRY_SAMPLE_FAULT];
}

void am_encode_targets_ack(const am_targets_ack *x, uint8_t *b)
{
    am_put_u32(b + AM_OFF_TARGETS_ACK_NEXT, x->next);
    am_put_u32(b + AM_OFF_TARGETS_ACK_HEAD, x->head);
    am_put_u16(b + AM_OFF_TARGETS_ACK_FREE, x->free);
    b[AM_OFF_TARGETS_ACK_ACCEPTED] = x->accepted;
    b[AM_OFF_TARGETS_ACK_FAULT] = x->fault;
    am_put_u16(b + AM_OFF_TARGETS_ACK_STATUS, x->status);
    am_put_u32(b + AM_OFF_TARGETS_ACK_UNDERRUNS, x->underruns);
}

void am_decode_targets_ack(const uint8_t *b, am_targets_ack *x)
{
    x->next = am_get_u32(b + AM_OFF_TARGETS_ACK_NEXT);
    x->head = am_get_u32(b + AM_OFF_TARGETS_ACK_HEAD);
    x->free = am_get_u16(b + AM_OFF_TARGETS_ACK_FREE);
    x->accepted = b[AM_OFF_TARGETS_ACK_ACCEPTED];
    x->fault = b[AM_OFF_TARGETS_ACK_FAULT];
    x->status = am_get_u16(b + AM_OFF_TARGETS_ACK_STATUS);
    x->underruns = am_get_u32(b + AM_OFF_TARGETS_ACK_UNDERRUNS);
}

void am_encode_exchange(const am_exchange *x, uint8_t *b)
{
    am_put_f64(b + AM_OFF_EXCHANGE_TARGET_PA, x->target_pa);
    am_put_f64(b + AM_OFF_EXCHANGE_MEASURED_PA, x->measured_pa);
    am_put_f64(b + AM_OFF_EXCHANGE_EXCITATION_V, x->excitation_v);
    am_put_f64(b + AM_OFF_EXCHANGE_CEILING_V, x->ceiling_v);
}

void am_decode_exchange(const uint8_t *b, am_exchange *x)
{
    x->target_pa = am_get_f64(b + AM_OFF_EXCHANGE_TARGET_PA);
    x->measured_pa = am_get_f64(b + AM_OFF_EXCHANGE_MEASURED_PA);
    x->excitation_v = am_get_f64(b + AM_OFF_EXCHANGE_EXCITATION_V);
    x->ceiling_v = am_get_f64(b + AM_OFF_EXCHANGE_CEILING_V);
}

void am_encode_exchange_reply(const am_exchange_reply *x, uint8_t *b)
{
    am_put_f64(b + AM_OFF_EXCHANGE_REPLY_COMMAND_V, x->command_v);
    am_put_f64(b + AM_OFF_EXCHANGE_REPLY_K_HAT, x->k_hat);
    am_put_f64(b + AM_OFF_EXCHANGE_REPLY_KI, x->ki);
    am_put_u16(b + AM_OFF_EXCHANGE_REPLY_STATUS, x->status);
    b[AM_OFF_EXCHANGE_REPLY_FAULT] = x->fault;
}

void am_decode_exchange_reply(const uint8_t *b, am_exchange_reply *x)
{
    x->command_v = am_get_f64(b + AM_OFF_EXCHANGE_REPLY_COMMAND_V);
    x->k_hat = am_get_f64(b + AM_OFF_EXCHANGE_REPLY_K_HAT);
    x->ki = am_get_f64(b + AM_OFF_EXCHANGE_REPLY_KI);
    x->status = am_get_u16(b + AM_OFF_EXCHANGE_REPLY_STATUS);
    x->fault = b[AM_OFF_EXCHANGE_REPLY_FAULT];
}

void am_encode_banner(const am_banner *x, uint8_t *b)
{
    am_put_u16(b + AM_OFF_BANNER_PROTOCOL_VERSION, x->protocol_version);
    b[AM_OFF_BANNER_FW_MAJOR] = x->fw_major;
    b[AM_OFF_BANNER_FW_MINOR] = x->fw_minor;
    b[AM_OFF_BANNER_FW_PATCH] = x->fw_patch;
    b[AM_OFF_BANNER_RESERVED] = 0;
    for (int i = 0; i < AM_BUILD_ID_LEN; i++)
        b[AM_OFF_BANNER_BUILD_ID + i] = (uint8_t)x->build_id[i];
    for (int i = 0; i < AM_BOARD_LEN; i++)
        b[AM_OFF_BANNER_BOARD + i] = (uint8_t)x->board[i];
    am_put_u16(b + AM_OFF_BANNER_MAX_PAYLOAD, x->max_payload);
    b[AM_OFF_BANNER_N_LAW] = x->n_law;
    b[AM_OFF_BANNER_N_SAFETY] = x->n_safety;
}

void am_decode_banner(const uint8_t *b, am_banner *x)
{
    x->protocol_version = am_get_u16(b + AM_OFF_BANNER_PROTOCOL_VERSION);
    x->fw_major = b[AM_OFF_BANNER_FW_MAJOR];
    x->fw_minor = b[AM_OFF_BANNER_FW_MINOR];
    x->fw_patch = b[AM_OFF_BANNER_FW_PATCH];
    for (int i = 0; i < AM_BUILD_ID_LEN; i++)
        x->build_id[i] = (char)b[AM_OFF_BANNER_BUILD_ID + i];
    for (int i = 0; i < AM_BOARD_LEN; i++)
        x->board[i] = (char)b[AM_OFF_BANNER_BOARD + i];
    x->max_payload = am_get_u16(b + AM_OFF_BANNER_MAX_PAYLOAD);
    x->n_law = b[AM_OFF_BANNER_N_LAW];
    x->n_safety = b[AM_OFF_BANNER_N_SAFETY];
}
/* </wire codecs> */

#define AM_N_SETTINGS (AM_SETTINGS_N_LAW + AM_SETTINGS_N_SAFETY)
_Static_assert(AM_OFF_SETTINGS_SAFETY == AM_OFF_SETTINGS_LAW + 8 * AM_SETTINGS_N_LAW &&
                   AM_OFF_SETTINGS_HASH == AM_OFF_SETTINGS_LAW + 8 * AM_N_SETTINGS,
               "the settings hash covers the law and safety bytes, contiguous");

void am_encode_settings(const double *law, const double *safety, uint8_t *b)
{
    b[AM_OFF_SETTINGS_N_LAW] = AM_SETTINGS_N_LAW;
    b[AM_OFF_SETTINGS_N_SAFETY] = AM_SETTINGS_N_SAFETY;
    b[AM_OFF_SETTINGS_RESERVED] = b[AM_OFF_SETTINGS_RESERVED + 1] = 0;
    for (int i = 0; i < AM_SETTINGS_N_LAW; i++)
        am_put_f64(b + AM_OFF_SETTINGS_LAW + 8 * i, law[i]);
    for (int i = 0; i < AM_SETTINGS_N_SAFETY; i++)
        am_put_f64(b + AM_OFF_SETTINGS_LAW + 8 * (AM_SETTINGS_N_LAW + i), safety[i]);
    am_put_u32(b + AM_OFF_SETTINGS_HASH, am_crc32(b + AM_OFF_SETTINGS_LAW, 8 * AM_N_SETTINGS));
}

int am_decode_settings(const uint8_t *b, double *law, double *safety, uint32_t *hash)
{
    *hash = 0;
    if (b[AM_OFF_SETTINGS_N_LAW] != AM_SETTINGS_N_LAW || b[AM_OFF_SETTINGS_N_SAFETY] != AM_SETTINGS_N_SAFETY)
        return AM_E_LENGTH;
    *hash = am_crc32(b + AM_OFF_SETTINGS_LAW, 8 * AM_N_SETTINGS);
    for (int i = 0; i < AM_SETTINGS_N_LAW; i++)
        law[i] = am_get_f64(b + AM_OFF_SETTINGS_LAW + 8 * i);
    for (int i = 0; i < AM_SETTINGS_N_SAFETY; i++)
        safety[i] = am_get_f64(b + AM_OFF_SETTINGS_LAW + 8 * (AM_SETTINGS_N_LAW + i));
    return *hash == am_get_u32(b + AM_OFF_SETTINGS_HASH) ? AM_E_OK : AM_E_SETTINGS_HASH;
}
