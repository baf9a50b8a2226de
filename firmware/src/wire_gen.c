/* The payload codecs, generated from artmouth/firmware/wire_spec.py by python -m artmouth.firmware.wire_gen: do not edit. No heap, no libc. */
#include "protocol.h"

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
