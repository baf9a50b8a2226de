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

/* 2: board-mode streaming (STREAM, TARGETS, TELEMETRY); 3: law state of 11 values (S_K_HOLD);
 * overridable to build a mismatching test firmware */
#ifndef AM_PROTOCOL_VERSION
#define AM_PROTOCOL_VERSION 4
#endif
#define AM_FW_VERSION_MAJOR 0
#define AM_FW_VERSION_MINOR 2
#define AM_FW_VERSION_PATCH 0

#define AM_HEADER_LEN 5   /* type + seq */
#define AM_CRC_LEN 2
#define AM_PAYLOAD_MAX 480
#define AM_RAW_MAX (AM_HEADER_LEN + AM_PAYLOAD_MAX + AM_CRC_LEN)
#define AM_WIRE_MAX (AM_RAW_MAX + AM_RAW_MAX / 254 + 2) /* COBS overhead + delimiter */

enum am_frame_type {
    AM_T_HELLO = 0x01,        /* host: u16 protocol version */
    AM_T_SETTINGS = 0x02,     /* host: law + safety parameters + CRC-32 */
    AM_T_SET_STATE = 0x03,    /* host: 10 x f64 law state */
    AM_T_GET_STATE = 0x04,    /* host: (empty) */
    AM_T_EXCHANGE = 0x10,     /* host: one control period's inputs */
    AM_T_TARGETS = 0x11,      /* host (board streaming): ring entries first..first+n-1 */
    AM_T_STREAM = 0x12,       /* host (board streaming): decimation, prefill; resets the ring */
    AM_T_HEARTBEAT = 0x20,    /* host: (empty) */
    AM_T_CLOSE = 0x30,        /* host: latch the fail-safe state */
    AM_T_STOP = 0x31,         /* host: clean stop */
    AM_T_REPLY = 0x80,        /* bit set on every firmware reply */
    AM_T_BANNER = 0x81,       /* fw: reply to HELLO, and sent once at boot */
    AM_T_SETTINGS_ACK = 0x82,
    AM_T_STATE_SET_ACK = 0x83,
    AM_T_STATE = 0x84,
    AM_T_EXCHANGE_REPLY = 0x90,
    AM_T_TARGETS_ACK = 0x91,
    AM_T_STREAM_ACK = 0x92,
    AM_T_HEARTBEAT_ACK = 0xA0,
    AM_T_CLOSE_ACK = 0xB0,
    AM_T_STOP_ACK = 0xB1,
    AM_T_TELEMETRY = 0xC0,    /* fw (board streaming), unsolicited: measured samples */
    AM_T_ERROR = 0xFF,        /* fw: u8 code, u8 offending type, u16 detail */
};

enum am_error_code {
    AM_E_OK = 0,
    AM_E_CRC = 1,            /* CRC mismatch */
    AM_E_FRAMING = 2,        /* invalid COBS, or shorter than a header + CRC */
    AM_E_TOO_LONG = 3,       /* longer than AM_WIRE_MAX before a delimiter */
    AM_E_UNKNOWN_TYPE = 4,
    AM_E_LENGTH = 5,         /* payload length wrong for the type */
    AM_E_NOT_CONFIGURED = 6, /* EXCHANGE/SET_STATE before accepted SETTINGS */
    AM_E_VERSION = 7,        /* HELLO with another protocol version */
    AM_E_LINK_LOST = 8,      /* unsolicited: the link watchdog tripped */
    AM_E_SETTINGS_HASH = 9,  /* settings hash mismatch (also in the SETTINGS_ACK) */
    AM_E_SETTINGS_INVALID = 10, /* parameters out of range / not finite */
    AM_E_BUFFER = 11,        /* an output buffer is too small (codec API only) */
    AM_E_STREAM = 12,        /* STREAM with a decimation or prefill out of range; TARGETS while not streaming */
};

/* payload sizes */
#define AM_LEN_HELLO 2
#define AM_BUILD_ID_LEN 16
#define AM_BOARD_LEN 16
#define AM_LEN_BANNER (2 + 3 + 1 + AM_BUILD_ID_LEN + AM_BOARD_LEN + 2 + 1 + 1)
#define AM_SETTINGS_N_LAW 33
#define AM_SETTINGS_N_SAFETY 25
#define AM_LEN_SETTINGS (4 + 8 * (AM_SETTINGS_N_LAW + AM_SETTINGS_N_SAFETY) + 4)
#define AM_LEN_SETTINGS_ACK 6
#define AM_LEN_LAW_STATE (8 * 11) /* AM_LAW_N_STATE float64 (asserted in app.c) */
#define AM_LEN_STATE (AM_LEN_LAW_STATE + 8 * 8 + 4 + 4 + 1 + 1 + 2)
#define AM_LEN_EXCHANGE 32
#define AM_LEN_EXCHANGE_REPLY 27
#define AM_LEN_HEARTBEAT_ACK 16
#define AM_LEN_STATUS 3          /* CLOSE_ACK, STOP_ACK: u16 status, u8 fault */
#define AM_LEN_ERROR 4
#define AM_LEN_STREAM 4          /* u16 decimation, u16 prefill */
#define AM_LEN_STREAM_ACK 8      /* u16 decimation, u16 prefill, u16 capacity, u8 per frame, u8 0 */
#define AM_TARGETS_HDR 8         /* u32 first, u8 n, 3 x u8 0 */
#define AM_TARGET_ENTRY 12       /* f32 target_pa, f32 excitation_v, f32 ceiling_v */
#define AM_TARGETS_MAX ((AM_PAYLOAD_MAX - AM_TARGETS_HDR) / AM_TARGET_ENTRY) /* 39 */
#define AM_LEN_TARGETS_ACK 18
#define AM_TELEMETRY_HDR 8       /* u32 first, u8 n, u8 0, u16 underruns */
#define AM_TELEMETRY_SAMPLE 23   /* f32 target, measured, command, k_hat, ki; u16 status; u8 fault */
#define AM_TELEMETRY_MAX ((AM_PAYLOAD_MAX - AM_TELEMETRY_HDR) / AM_TELEMETRY_SAMPLE) /* 20 */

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

/* typed payloads */
typedef struct {
    double target_pa, measured_pa, excitation_v, ceiling_v;
} am_exchange;
typedef struct {
    double command_v, k_hat, ki;
    uint16_t status;
    uint8_t fault;
} am_exchange_reply;
typedef struct {
    uint16_t protocol_version;
    uint8_t fw_major, fw_minor, fw_patch;
    char build_id[AM_BUILD_ID_LEN];
    char board[AM_BOARD_LEN];
    uint16_t max_payload;
    uint8_t n_law, n_safety;
} am_banner;

/* board streaming: one ring entry (the setpoints of `decimation` periods) and one telemetry sample */
typedef struct {
    float target_pa, excitation_v, ceiling_v;
} am_target_entry;
typedef struct {
    float target_pa, measured_pa, command_v, k_hat, ki;
    uint16_t status;
    uint8_t fault;
} am_telemetry_sample;
typedef struct {
    uint32_t next;      /* the first entry index >= the next to run that the ring does not hold */
    uint32_t head;      /* the next entry to run (entries before it ran, or were skipped by an underrun) */
    uint16_t free;      /* entries the ring can take from `next` on */
    uint8_t accepted;   /* entries of the acknowledged frame stored */
    uint8_t fault;
    uint16_t status;
    uint32_t underruns; /* entries that found the ring empty (the last one held) */
} am_targets_ack;

void am_encode_target_entry(const am_target_entry *e, uint8_t *b);
void am_decode_target_entry(const uint8_t *b, am_target_entry *e);
void am_encode_telemetry_sample(const am_telemetry_sample *t, uint8_t *b);
void am_decode_telemetry_sample(const uint8_t *b, am_telemetry_sample *t);
void am_encode_targets_ack(const am_targets_ack *a, uint8_t *b);
void am_decode_targets_ack(const uint8_t *b, am_targets_ack *a);

void am_encode_exchange(const am_exchange *x, uint8_t *b);
void am_decode_exchange(const uint8_t *b, am_exchange *x);
void am_encode_exchange_reply(const am_exchange_reply *r, uint8_t *b);
void am_decode_exchange_reply(const uint8_t *b, am_exchange_reply *r);
void am_encode_banner(const am_banner *x, uint8_t *b);
void am_decode_banner(const uint8_t *b, am_banner *x);
/* settings: law[33], safety[25]; encode computes and appends the CRC-32 of the parameter bytes */
void am_encode_settings(const double *law, const double *safety, uint8_t *b);
/* decode: returns AM_E_OK, AM_E_LENGTH (counts differ) or AM_E_SETTINGS_HASH; *hash = the CRC-32 computed */
int am_decode_settings(const uint8_t *b, double *law, double *safety, uint32_t *hash);

#endif
