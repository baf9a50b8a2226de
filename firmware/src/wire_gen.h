/* The wire protocol's layout, generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen: do not edit.
 * docs/wire-protocol.md describes it; protocol.h declares the framing (COBS, CRC) around it. */
#ifndef AM_WIRE_GEN_H
#define AM_WIRE_GEN_H

#include <stdint.h>

/* protocol versions: 2: board streaming (STREAM, TARGETS, TELEMETRY); 3: law state of 11 values (S_K_HOLD); 4: 25 safety parameters (the armature governor of the flow-limit interlock).
 * Overridable to build a mismatching test firmware. */
#ifndef AM_PROTOCOL_VERSION
#define AM_PROTOCOL_VERSION 4
#endif
#define AM_FW_VERSION_MAJOR 0
#define AM_FW_VERSION_MINOR 2
#define AM_FW_VERSION_PATCH 0

#define AM_HEADER_LEN 5 /* type + seq */
#define AM_CRC_LEN 2
#define AM_PAYLOAD_MAX 480
#define AM_RAW_MAX (AM_HEADER_LEN + AM_PAYLOAD_MAX + AM_CRC_LEN)
#define AM_WIRE_MAX (AM_RAW_MAX + AM_RAW_MAX / 254 + 2) /* COBS overhead + delimiter */
#define AM_BUILD_ID_LEN 16
#define AM_BOARD_LEN 16
#define AM_SETTINGS_N_LAW 33
#define AM_SETTINGS_N_SAFETY 25

enum am_frame_type {
    AM_T_HELLO = 0x01, /* host: BANNER, or ERROR `VERSION` */
    AM_T_SETTINGS = 0x02, /* host: SETTINGS_ACK */
    AM_T_SET_STATE = 0x03, /* host: STATE_SET_ACK, ERROR `NOT_CONFIGURED` */
    AM_T_GET_STATE = 0x04, /* host: STATE */
    AM_T_EXCHANGE = 0x10, /* host: EXCHANGE_REPLY, ERROR `NOT_CONFIGURED` */
    AM_T_TARGETS = 0x11, /* host: TARGETS_ACK, ERROR `STREAM` (no stream) / `LENGTH` */
    AM_T_STREAM = 0x12, /* host: STREAM_ACK, ERROR `NOT_CONFIGURED` / `STREAM` (board mode) */
    AM_T_HEARTBEAT = 0x20, /* host: HEARTBEAT_ACK */
    AM_T_CLOSE = 0x30, /* host: CLOSE_ACK; latches the fail-safe state */
    AM_T_STOP = 0x31, /* host: STOP_ACK; clean stop */
    AM_T_REPLY = 0x80, /* bit set on every firmware reply */
    AM_T_BANNER = 0x81, /* fw: sent once at boot (seq 0) and in reply to HELLO */
    AM_T_SETTINGS_ACK = 0x82, /* fw */
    AM_T_STATE_SET_ACK = 0x83, /* fw */
    AM_T_STATE = 0x84, /* fw */
    AM_T_EXCHANGE_REPLY = 0x90, /* fw */
    AM_T_TARGETS_ACK = 0x91, /* fw */
    AM_T_STREAM_ACK = 0x92, /* fw */
    AM_T_HEARTBEAT_ACK = 0xA0, /* fw */
    AM_T_CLOSE_ACK = 0xB0, /* fw */
    AM_T_STOP_ACK = 0xB1, /* fw */
    AM_T_TELEMETRY = 0xC0, /* fw: unsolicited, seq 0 */
    AM_T_ERROR = 0xFF, /* fw */
};

enum am_error_code {
    AM_E_OK = 0, /* no error */
    AM_E_CRC = 1, /* CRC mismatch */
    AM_E_FRAMING = 2, /* invalid COBS, or shorter than a header and its CRC */
    AM_E_TOO_LONG = 3, /* no delimiter within the longest frame */
    AM_E_UNKNOWN_TYPE = 4, /* a type this firmware does not know */
    AM_E_LENGTH = 5, /* payload length wrong for its type (detail: length received) */
    AM_E_NOT_CONFIGURED = 6, /* EXCHANGE, SET_STATE or STREAM before accepted settings (or after STOP) */
    AM_E_VERSION = 7, /* HELLO with another protocol version (detail: the firmware's) */
    AM_E_LINK_LOST = 8, /* unsolicited, once, when the watchdog trips (detail: the fault code) */
    AM_E_SETTINGS_HASH = 9, /* (SETTINGS_ACK reason) the carried hash is not the computed one */
    AM_E_SETTINGS_INVALID = 10, /* (SETTINGS_ACK reason) parameters out of range or not finite */
    AM_E_BUFFER = 11, /* an output buffer is too small (the C codec API only, never on the wire) */
    AM_E_STREAM = 12, /* STREAM with a decimation outside 1..1000 or a prefill outside 1..capacity (detail: the decimation); TARGETS while no stream runs */
};

/* status flags (the status:u16 fields) */
enum {
    AM_STATUS_CONFIGURED = 1u << 0, /* settings accepted */
    AM_STATUS_RUNNING = 1u << 1, /* the controller computed this command */
    AM_STATUS_FAULT = 1u << 2, /* a trip is latched (the fault code says which) */
    AM_STATUS_CLOSED = 1u << 3, /* the host's close is latched */
    AM_STATUS_LINK_LOST = 1u << 4, /* the link watchdog tripped */
    AM_STATUS_CEILING = 1u << 5, /* the flow-limit interlock (its governor) cut the command */
    AM_STATUS_SEQ_GAP = 1u << 6, /* a sequence number was skipped since the last reply */
    AM_STATUS_UNDERRUN = 1u << 7, /* board streaming: this entry found the ring empty (last setpoints held) */
    AM_STATUS_STREAMING = 1u << 8, /* board streaming: the timer's periods consume the ring */
};

/* fault codes (fault:u8): the kernel's FAULT_* plus the link's */
enum {
    AM_FAULT_NONE = 0, /* none */
    AM_FAULT_OVERPRESSURE = 1, /* overpressure */
    AM_FAULT_RATE = 2, /* pressure rate */
    AM_FAULT_NAN = 3, /* sensor reading not a number */
    AM_FAULT_STUCK = 4, /* sensor reading stuck */
    AM_FAULT_SATURATION = 5, /* sensor at full scale */
    AM_FAULT_LINK_LOST = 6, /* link lost */
    AM_FAULT_UNDERRUN = 7, /* target stream ran out (ring underrun) */
};

/* payloads: field offsets and lengths (bytes) */
#define AM_OFF_HELLO_PROTOCOL_VERSION 0 /* u16 */
#define AM_LEN_HELLO 2
#define AM_OFF_BANNER_PROTOCOL_VERSION 0 /* u16 */
#define AM_OFF_BANNER_FW_MAJOR 2 /* u8 */
#define AM_OFF_BANNER_FW_MINOR 3 /* u8 */
#define AM_OFF_BANNER_FW_PATCH 4 /* u8 */
#define AM_OFF_BANNER_RESERVED 5 /* u8 */
#define AM_OFF_BANNER_BUILD_ID 6 /* char[16] */
#define AM_OFF_BANNER_BOARD 22 /* char[16] */
#define AM_OFF_BANNER_MAX_PAYLOAD 38 /* u16 */
#define AM_OFF_BANNER_N_LAW 40 /* u8 */
#define AM_OFF_BANNER_N_SAFETY 41 /* u8 */
#define AM_LEN_BANNER 42
#define AM_OFF_SETTINGS_N_LAW 0 /* u8 */
#define AM_OFF_SETTINGS_N_SAFETY 1 /* u8 */
#define AM_OFF_SETTINGS_RESERVED 2 /* u8[2] */
#define AM_OFF_SETTINGS_LAW 4 /* f64[33] */
#define AM_OFF_SETTINGS_SAFETY 268 /* f64[25] */
#define AM_OFF_SETTINGS_HASH 468 /* u32 */
#define AM_LEN_SETTINGS 472
#define AM_OFF_SETTINGS_ACK_HASH 0 /* u32 */
#define AM_OFF_SETTINGS_ACK_ACCEPTED 4 /* u8 */
#define AM_OFF_SETTINGS_ACK_REASON 5 /* u8 */
#define AM_LEN_SETTINGS_ACK 6
#define AM_OFF_LAW_STATE_LAW_STATE 0 /* f64[11] */
#define AM_LEN_LAW_STATE 88
#define AM_OFF_STATE_LAW_STATE 0 /* f64[11] */
#define AM_OFF_STATE_PF 88 /* f64 */
#define AM_OFF_STATE_RATE 96 /* f64 */
#define AM_OFF_STATE_RATE_SLOW 104 /* f64 */
#define AM_OFF_STATE_STUCK_COUNT 112 /* f64 */
#define AM_OFF_STATE_STUCK_LAST 120 /* f64 */
#define AM_OFF_STATE_STUCK_CMD 128 /* f64 */
#define AM_OFF_STATE_LAST_CMD 136 /* f64 */
#define AM_OFF_STATE_FAULT_VALUE 144 /* f64 */
#define AM_OFF_STATE_INDEX 152 /* u32 */
#define AM_OFF_STATE_FAULT_INDEX 156 /* u32 */
#define AM_OFF_STATE_FAULT 160 /* u8 */
#define AM_OFF_STATE_CLOSED 161 /* u8 */
#define AM_OFF_STATE_STATUS 162 /* u16 */
#define AM_LEN_STATE 164
#define AM_OFF_EXCHANGE_TARGET_PA 0 /* f64 */
#define AM_OFF_EXCHANGE_MEASURED_PA 8 /* f64 */
#define AM_OFF_EXCHANGE_EXCITATION_V 16 /* f64 */
#define AM_OFF_EXCHANGE_CEILING_V 24 /* f64 */
#define AM_LEN_EXCHANGE 32
#define AM_OFF_EXCHANGE_REPLY_COMMAND_V 0 /* f64 */
#define AM_OFF_EXCHANGE_REPLY_K_HAT 8 /* f64 */
#define AM_OFF_EXCHANGE_REPLY_KI 16 /* f64 */
#define AM_OFF_EXCHANGE_REPLY_STATUS 24 /* u16 */
#define AM_OFF_EXCHANGE_REPLY_FAULT 26 /* u8 */
#define AM_LEN_EXCHANGE_REPLY 27
#define AM_OFF_STREAM_DECIMATION 0 /* u16 */
#define AM_OFF_STREAM_PREFILL 2 /* u16 */
#define AM_LEN_STREAM 4
#define AM_OFF_STREAM_ACK_DECIMATION 0 /* u16 */
#define AM_OFF_STREAM_ACK_PREFILL 2 /* u16 */
#define AM_OFF_STREAM_ACK_CAPACITY 4 /* u16 */
#define AM_OFF_STREAM_ACK_PER_FRAME 6 /* u8 */
#define AM_OFF_STREAM_ACK_RESERVED 7 /* u8 */
#define AM_LEN_STREAM_ACK 8
#define AM_OFF_TARGETS_HDR_FIRST 0 /* u32 */
#define AM_OFF_TARGETS_HDR_N 4 /* u8 */
#define AM_OFF_TARGETS_HDR_RESERVED 5 /* u8[3] */
#define AM_TARGETS_HDR 8
#define AM_OFF_TARGET_ENTRY_TARGET_PA 0 /* f32 */
#define AM_OFF_TARGET_ENTRY_EXCITATION_V 4 /* f32 */
#define AM_OFF_TARGET_ENTRY_CEILING_V 8 /* f32 */
#define AM_TARGET_ENTRY 12
#define AM_OFF_TARGETS_ACK_NEXT 0 /* u32 */
#define AM_OFF_TARGETS_ACK_HEAD 4 /* u32 */
#define AM_OFF_TARGETS_ACK_FREE 8 /* u16 */
#define AM_OFF_TARGETS_ACK_ACCEPTED 10 /* u8 */
#define AM_OFF_TARGETS_ACK_FAULT 11 /* u8 */
#define AM_OFF_TARGETS_ACK_STATUS 12 /* u16 */
#define AM_OFF_TARGETS_ACK_UNDERRUNS 14 /* u32 */
#define AM_LEN_TARGETS_ACK 18
#define AM_OFF_TELEMETRY_HDR_FIRST 0 /* u32 */
#define AM_OFF_TELEMETRY_HDR_N 4 /* u8 */
#define AM_OFF_TELEMETRY_HDR_RESERVED 5 /* u8 */
#define AM_OFF_TELEMETRY_HDR_UNDERRUNS 6 /* u16 */
#define AM_TELEMETRY_HDR 8
#define AM_OFF_TELEMETRY_SAMPLE_TARGET_PA 0 /* f32 */
#define AM_OFF_TELEMETRY_SAMPLE_MEASURED_PA 4 /* f32 */
#define AM_OFF_TELEMETRY_SAMPLE_COMMAND_V 8 /* f32 */
#define AM_OFF_TELEMETRY_SAMPLE_K_HAT 12 /* f32 */
#define AM_OFF_TELEMETRY_SAMPLE_KI 16 /* f32 */
#define AM_OFF_TELEMETRY_SAMPLE_STATUS 20 /* u16 */
#define AM_OFF_TELEMETRY_SAMPLE_FAULT 22 /* u8 */
#define AM_TELEMETRY_SAMPLE 23
#define AM_OFF_HEARTBEAT_ACK_STATUS 0 /* u16 */
#define AM_OFF_HEARTBEAT_ACK_FAULT 2 /* u8 */
#define AM_OFF_HEARTBEAT_ACK_RESERVED 3 /* u8 */
#define AM_OFF_HEARTBEAT_ACK_FRAMES_OK 4 /* u32 */
#define AM_OFF_HEARTBEAT_ACK_FRAMES_BAD 8 /* u32 */
#define AM_OFF_HEARTBEAT_ACK_PERIODS 12 /* u32 */
#define AM_LEN_HEARTBEAT_ACK 16
#define AM_OFF_STATUS_STATUS 0 /* u16 */
#define AM_OFF_STATUS_FAULT 2 /* u8 */
#define AM_LEN_STATUS 3
#define AM_OFF_ERROR_CODE 0 /* u8 */
#define AM_OFF_ERROR_REF_TYPE 1 /* u8 */
#define AM_OFF_ERROR_DETAIL 2 /* u16 */
#define AM_LEN_ERROR 4
#define AM_TARGETS_MAX ((AM_PAYLOAD_MAX - AM_TARGETS_HDR) / AM_TARGET_ENTRY) /* 39 */
#define AM_TELEMETRY_MAX ((AM_PAYLOAD_MAX - AM_TELEMETRY_HDR) / AM_TELEMETRY_SAMPLE) /* 20 */

/* typed payloads */
typedef struct {
    uint16_t protocol_version; /* 4 */
    uint8_t fw_major; /* firmware version (0.2.0) */
    uint8_t fw_minor;
    uint8_t fw_patch;
    char build_id[AM_BUILD_ID_LEN]; /* NUL-padded: the first 16 hex digits of a SHA-256 over the firmware sources (`make build-id`; `artmouth.firmware.build.build_id()` recomputes it, so the host can tell a stale ELF) */
    char board[AM_BOARD_LEN]; /* NUL-padded: `mps2-an500`, `mps2-an500-sh`, `nucleo-h743zi`, `host` */
    uint16_t max_payload; /* 480 */
    uint8_t n_law; /* the law parameter count SETTINGS carries */
    uint8_t n_safety; /* the safety parameter count SETTINGS carries */
} am_banner;
typedef struct {
    double target_pa;
    double measured_pa;
    double excitation_v;
    double ceiling_v;
} am_exchange;
typedef struct {
    double command_v;
    double k_hat;
    double ki;
    uint16_t status;
    uint8_t fault;
} am_exchange_reply;
typedef struct {
    float target_pa;
    float excitation_v;
    float ceiling_v;
} am_target_entry;
typedef struct {
    uint32_t next;
    uint32_t head;
    uint16_t free;
    uint8_t accepted;
    uint8_t fault;
    uint16_t status;
    uint32_t underruns;
} am_targets_ack;
typedef struct {
    float target_pa;
    float measured_pa;
    float command_v;
    float k_hat;
    float ki;
    uint16_t status;
    uint8_t fault;
} am_telemetry_sample;

void am_encode_banner(const am_banner *x, uint8_t *b);
void am_decode_banner(const uint8_t *b, am_banner *x);
void am_encode_exchange(const am_exchange *x, uint8_t *b);
void am_decode_exchange(const uint8_t *b, am_exchange *x);
void am_encode_exchange_reply(const am_exchange_reply *x, uint8_t *b);
void am_decode_exchange_reply(const uint8_t *b, am_exchange_reply *x);
void am_encode_target_entry(const am_target_entry *x, uint8_t *b);
void am_decode_target_entry(const uint8_t *b, am_target_entry *x);
void am_encode_targets_ack(const am_targets_ack *x, uint8_t *b);
void am_decode_targets_ack(const uint8_t *b, am_targets_ack *x);
void am_encode_telemetry_sample(const am_telemetry_sample *x, uint8_t *b);
void am_decode_telemetry_sample(const uint8_t *b, am_telemetry_sample *x);

#endif
