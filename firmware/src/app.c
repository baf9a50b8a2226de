#include "app.h"

_Static_assert(AM_LEN_LAW_STATE == 8 * AM_LAW_N_STATE, "SET_STATE/STATE carry the whole law state");
_Static_assert(AM_OFF_STATE_INDEX == AM_OFF_STATE_PF + 8 * 8, "STATE: the safety layer's 8 float64, contiguous");

static void copy_str(char *dst, const char *src, int n)
{
    int i = 0;
    for (; i < n && src[i]; i++)
        dst[i] = src[i];
    for (; i < n; i++)
        dst[i] = 0;
}

void am_app_init(am_app *a, const char *board, am_write_fn write, int lockstep)
{
    a->ctrl.configured = 0;
    am_safety_init(&a->ctrl.safety_state);
    am_rx_init(&a->rx);
    a->write = write;
    a->board = board;
    a->lockstep = lockstep;
    a->next_seq = 0;
    a->have_seq = 0;
    a->seq_gap = 0;
    a->frames_ok = a->frames_bad = 0;
    a->stop_requested = 0;
    a->link_reported = 0;
    a->latest.target_pa = 0.0;
    a->latest.measured_pa = 0.0;
    a->latest.excitation_v = 0.0;
    a->latest.ceiling_v = 0.0;
    a->out.command_v = AM_FAILSAFE_DEFAULT_V;
    a->out.k_hat = a->out.ki = 0.0;
    a->out.fault = 0;
    a->out.status = 0;
    a->stream.state = AM_STREAM_OFF;
    a->stream.tm_ready = 0;
}

static void send(am_app *a, uint8_t type, uint32_t seq, const uint8_t *payload, size_t n)
{
    size_t w = am_frame_encode(type, seq, payload, n, a->tx, sizeof a->tx);
    if (w)
        a->write(a->tx, w);
}

static void send_error(am_app *a, uint8_t code, uint8_t ref_type, uint32_t seq, uint16_t detail)
{
    uint8_t b[AM_LEN_ERROR];
    b[AM_OFF_ERROR_CODE] = code;
    b[AM_OFF_ERROR_REF_TYPE] = ref_type;
    am_put_u16(b + AM_OFF_ERROR_DETAIL, detail);
    send(a, AM_T_ERROR, seq, b, sizeof b);
}

void am_app_send_banner(am_app *a, uint32_t seq)
{
    am_banner x;
    x.protocol_version = AM_PROTOCOL_VERSION;
    x.fw_major = AM_FW_VERSION_MAJOR;
    x.fw_minor = AM_FW_VERSION_MINOR;
    x.fw_patch = AM_FW_VERSION_PATCH;
    copy_str(x.build_id, AM_BUILD_ID, AM_BUILD_ID_LEN);
    copy_str(x.board, a->board, AM_BOARD_LEN);
    x.max_payload = AM_PAYLOAD_MAX;
    x.n_law = AM_SETTINGS_N_LAW;
    x.n_safety = AM_SETTINGS_N_SAFETY;
    uint8_t b[AM_LEN_BANNER];
    am_encode_banner(&x, b);
    send(a, AM_T_BANNER, seq, b, sizeof b);
}

static uint16_t status16(am_app *a)
{
    uint32_t st = am_control_status(&a->ctrl);
    if (a->seq_gap)
        st |= AM_STATUS_SEQ_GAP;
    a->seq_gap = 0;
    return (uint16_t)st;
}

static void send_status(am_app *a, uint8_t type, uint32_t seq)
{
    uint8_t b[AM_LEN_STATUS];
    am_put_u16(b + AM_OFF_STATUS_STATUS, status16(a));
    b[AM_OFF_STATUS_FAULT] = (uint8_t)a->ctrl.safety_state.fault;
    send(a, type, seq, b, sizeof b);
}

static void send_state(am_app *a, uint32_t seq)
{
    uint8_t b[AM_LEN_STATE];
    const double *ls = (const double *)&a->ctrl.law_state;
    const am_safety_state *s = &a->ctrl.safety_state;
    for (int i = 0; i < AM_LAW_N_STATE; i++)
        am_put_f64(b + AM_OFF_STATE_LAW_STATE + 8 * i, ls[i]);
    const double sd[8] = {s->pf, s->rate, s->rate_slow, s->stuck_count, s->stuck_last, s->stuck_cmd,
                          s->last_cmd, s->fault_value};
    for (int i = 0; i < 8; i++)
        am_put_f64(b + AM_OFF_STATE_PF + 8 * i, sd[i]);
    am_put_u32(b + AM_OFF_STATE_INDEX, s->index);
    am_put_u32(b + AM_OFF_STATE_FAULT_INDEX, s->fault_index);
    b[AM_OFF_STATE_FAULT] = (uint8_t)s->fault;
    b[AM_OFF_STATE_CLOSED] = (uint8_t)s->closed;
    am_put_u16(b + AM_OFF_STATE_STATUS, status16(a));
    send(a, AM_T_STATE, seq, b, sizeof b);
}

static void reply_exchange(am_app *a, uint32_t seq)
{
    am_exchange_reply r;
    r.command_v = a->out.command_v;
    r.k_hat = a->out.k_hat;
    r.ki = a->out.ki;
    r.status = (uint16_t)(a->out.status | (a->seq_gap ? AM_STATUS_SEQ_GAP : 0));
    a->seq_gap = 0;
    r.fault = (uint8_t)a->out.fault;
    uint8_t b[AM_LEN_EXCHANGE_REPLY];
    am_encode_exchange_reply(&r, b);
    send(a, AM_T_EXCHANGE_REPLY, seq, b, sizeof b);
}

/* ---- board streaming ---- */
static void stream_start(am_app *a, uint8_t type, uint32_t seq, const uint8_t *p)
{
    am_stream *s = &a->stream;
    uint16_t dec = am_get_u16(p + AM_OFF_STREAM_DECIMATION), prefill = am_get_u16(p + AM_OFF_STREAM_PREFILL);
    if (a->lockstep || !a->ctrl.configured) {
        send_error(a, AM_E_NOT_CONFIGURED, type, seq, 0);
        return;
    }
    if (dec < 1 || dec > 1000 || prefill < 1 || prefill > AM_RING_ENTRIES) {
        send_error(a, AM_E_STREAM, type, seq, dec);
        return;
    }
    s->state = AM_STREAM_OFF; /* the timer ignores the ring while it is reset */
    s->decimation = dec;
    s->prefill = prefill;
    s->head = s->entry = s->phase = s->or_status = 0;
    s->underruns = s->starved = s->tm_dropped = 0;
    s->cur.target_pa = 0.0f;
    s->cur.excitation_v = 0.0f;
    s->cur.ceiling_v = 0.0f;
    for (uint32_t i = 0; i < AM_RING_ENTRIES; i++)
        s->ring[i].valid = 0;
    s->tm[0].n = s->tm[1].n = 0;
    s->tm_fill = 0;
    s->tm_ready = 0;
    s->state = AM_STREAM_ARMED;
    uint8_t b[AM_LEN_STREAM_ACK];
    am_put_u16(b + AM_OFF_STREAM_ACK_DECIMATION, dec);
    am_put_u16(b + AM_OFF_STREAM_ACK_PREFILL, prefill);
    am_put_u16(b + AM_OFF_STREAM_ACK_CAPACITY, (uint16_t)AM_RING_ENTRIES);
    b[AM_OFF_STREAM_ACK_PER_FRAME] = (uint8_t)AM_TM_PER_FRAME;
    b[AM_OFF_STREAM_ACK_RESERVED] = 0;
    send(a, AM_T_STREAM_ACK, seq, b, sizeof b);
}

/* the first entry number >= head that the ring does not hold */
static uint32_t stream_next(const am_stream *s)
{
    uint32_t k = s->head;
    for (uint32_t i = 0; i < AM_RING_ENTRIES; i++, k++) {
        const am_ring_slot *r = &s->ring[k % AM_RING_ENTRIES];
        if (!r->valid || r->index != k)
            break;
    }
    return k;
}

static void stream_targets(am_app *a, uint32_t seq, const uint8_t *p)
{
    am_stream *s = &a->stream;
    uint32_t first = am_get_u32(p + AM_OFF_TARGETS_HDR_FIRST);
    uint32_t n = p[AM_OFF_TARGETS_HDR_N], accepted = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t e = first + i;
        if (e - s->head >= AM_RING_ENTRIES) /* already run (late), or beyond the ring */
            continue;
        am_ring_slot *r = &s->ring[e % AM_RING_ENTRIES];
        am_decode_target_entry(p + AM_TARGETS_HDR + AM_TARGET_ENTRY * i, &r->e);
        r->index = e;
        r->valid = 1;
        accepted++;
    }
    am_targets_ack k;
    k.next = stream_next(s);
    if (s->state == AM_STREAM_ARMED && k.next - s->head >= s->prefill)
        s->state = AM_STREAM_RUNNING; /* the next timer period runs entry 0 */
    k.head = s->head;
    k.free = (uint16_t)(AM_RING_ENTRIES - (k.next - s->head));
    k.accepted = (uint8_t)accepted;
    k.fault = (uint8_t)a->ctrl.safety_state.fault;
    k.status = (uint16_t)(am_control_status(&a->ctrl) | (s->state == AM_STREAM_RUNNING ? AM_STATUS_STREAMING : 0));
    k.underruns = s->underruns;
    uint8_t b[AM_LEN_TARGETS_ACK];
    am_encode_targets_ack(&k, b);
    send(a, AM_T_TARGETS_ACK, seq, b, sizeof b);
}

/* one timer period of a running stream */
static void stream_period(am_app *a, double measured_pa)
{
    am_stream *s = &a->stream;
    am_control *c = &a->ctrl;
    if (s->phase == 0) {
        am_ring_slot *r = &s->ring[s->head % AM_RING_ENTRIES];
        if (r->valid && r->index == s->head) {
            s->cur = r->e;
            r->valid = 0;
            s->starved = 0;
            s->or_status = 0;
        } else { /* underrun: hold the last setpoints, count it; the entry's time has passed */
            s->underruns++;
            s->or_status = AM_STATUS_UNDERRUN;
        }
        s->entry = s->head++;
    }
    if (s->or_status & AM_STATUS_UNDERRUN) {
        s->starved++;
        uint32_t limit = (uint32_t)c->safety.link_timeout;
        if (limit > 0 && s->starved >= limit && c->safety_state.fault == AM_FAULT_NONE) {
            c->safety_state.fault = AM_FAULT_UNDERRUN;
            c->safety_state.fault_index = c->safety_state.index;
            c->safety_state.fault_value = (double)s->starved;
        }
    }
    am_control_step(c, (double)s->cur.target_pa, measured_pa, (double)s->cur.excitation_v, (double)s->cur.ceiling_v,
                    &a->out);
    s->or_status |= a->out.status | AM_STATUS_STREAMING;
    if (++s->phase < s->decimation)
        return;
    s->phase = 0;
    am_tm_block *b = &s->tm[s->tm_fill];
    if (b->n == 0)
        b->first = s->entry;
    am_telemetry_sample *t = &b->samples[b->n++];
    t->target_pa = s->cur.target_pa;
    t->measured_pa = (float)measured_pa;
    t->command_v = (float)a->out.command_v;
    t->k_hat = (float)a->out.k_hat;
    t->ki = (float)a->out.ki;
    t->status = (uint16_t)s->or_status;
    t->fault = (uint8_t)a->out.fault;
    if (b->n == AM_TM_PER_FRAME) {
        if (!s->tm_ready) {
            s->tm_ready = 1 + s->tm_fill;
            s->tm_fill ^= 1u;
        } else {
            s->tm_dropped++; /* the main loop did not send the last block in time: the host sees the gap */
        }
        s->tm[s->tm_fill].n = 0;
    }
}

void am_app_poll(am_app *a)
{
    am_stream *s = &a->stream;
    uint32_t r = s->tm_ready;
    if (!r)
        return;
    const am_tm_block *b = &s->tm[r - 1];
    uint8_t *p = a->payload; /* not in use outside a frame's handling */
    am_put_u32(p + AM_OFF_TELEMETRY_HDR_FIRST, b->first);
    p[AM_OFF_TELEMETRY_HDR_N] = (uint8_t)b->n;
    p[AM_OFF_TELEMETRY_HDR_RESERVED] = 0;
    am_put_u16(p + AM_OFF_TELEMETRY_HDR_UNDERRUNS, (uint16_t)s->underruns);
    for (uint32_t i = 0; i < b->n; i++)
        am_encode_telemetry_sample(&b->samples[i], p + AM_TELEMETRY_HDR + AM_TELEMETRY_SAMPLE * i);
    size_t n = AM_TELEMETRY_HDR + AM_TELEMETRY_SAMPLE * b->n;
    s->tm_ready = 0;
    send(a, AM_T_TELEMETRY, 0, p, n);
}

static int expect_len(am_app *a, uint8_t type, uint32_t seq, size_t n, size_t want)
{
    if (n == want)
        return 1;
    send_error(a, AM_E_LENGTH, type, seq, (uint16_t)n);
    return 0;
}

static void handle(am_app *a, uint8_t type, uint32_t seq, const uint8_t *p, size_t n)
{
    am_control *c = &a->ctrl;
    switch (type) {
    case AM_T_HELLO:
        if (!expect_len(a, type, seq, n, AM_LEN_HELLO))
            return;
        if (am_get_u16(p + AM_OFF_HELLO_PROTOCOL_VERSION) != AM_PROTOCOL_VERSION) {
            send_error(a, AM_E_VERSION, type, seq, AM_PROTOCOL_VERSION);
            return;
        }
        am_app_send_banner(a, seq);
        return;
    case AM_T_SETTINGS: {
        if (!expect_len(a, type, seq, n, AM_LEN_SETTINGS))
            return;
        double law[AM_SETTINGS_N_LAW], safety[AM_SETTINGS_N_SAFETY];
        uint32_t hash;
        int rc = am_decode_settings(p, law, safety, &hash);
        if (rc == AM_E_OK && !am_control_configure(c, (const am_law_params *)law, (const am_safety_params *)safety))
            rc = AM_E_SETTINGS_INVALID;
        if (rc == AM_E_OK) {
            a->link_reported = 0;
            a->stream.state = AM_STREAM_OFF; /* new settings end a stream: the host sends STREAM again */
        }
        uint8_t b[AM_LEN_SETTINGS_ACK];
        am_put_u32(b + AM_OFF_SETTINGS_ACK_HASH, hash);
        b[AM_OFF_SETTINGS_ACK_ACCEPTED] = rc == AM_E_OK;
        b[AM_OFF_SETTINGS_ACK_REASON] = (uint8_t)rc;
        send(a, AM_T_SETTINGS_ACK, seq, b, sizeof b);
        return;
    }
    case AM_T_SET_STATE:
        if (!expect_len(a, type, seq, n, AM_LEN_LAW_STATE))
            return;
        if (!c->configured) {
            send_error(a, AM_E_NOT_CONFIGURED, type, seq, 0);
            return;
        }
        for (int i = 0; i < AM_LAW_N_STATE; i++)
            ((double *)&c->law_state)[i] = am_get_f64(p + AM_OFF_LAW_STATE_LAW_STATE + 8 * i);
        /* the host started the plant at an equilibrium: the armature rests at the controller's command */
        am_governor_settle(&c->governor, c->law_state.u_pi, c->safety.play_max_v);
        send_status(a, AM_T_STATE_SET_ACK, seq);
        return;
    case AM_T_GET_STATE:
        if (expect_len(a, type, seq, n, 0))
            send_state(a, seq);
        return;
    case AM_T_EXCHANGE: {
        if (!expect_len(a, type, seq, n, AM_LEN_EXCHANGE))
            return;
        if (!c->configured) {
            send_error(a, AM_E_NOT_CONFIGURED, type, seq, 0);
            return;
        }
        am_exchange x;
        am_decode_exchange(p, &x);
        if (a->lockstep) {
            am_control_step(c, x.target_pa, x.measured_pa, x.excitation_v, x.ceiling_v, &a->out);
        } else {
            a->latest = x; /* board: the timer's periods pick it up */
        }
        reply_exchange(a, seq);
        return;
    }
    case AM_T_STREAM:
        if (!expect_len(a, type, seq, n, AM_LEN_STREAM))
            return;
        stream_start(a, type, seq, p);
        return;
    case AM_T_TARGETS:
        if (n < AM_TARGETS_HDR || p[AM_OFF_TARGETS_HDR_N] < 1 || p[AM_OFF_TARGETS_HDR_N] > AM_TARGETS_MAX ||
            n != AM_TARGETS_HDR + (size_t)p[AM_OFF_TARGETS_HDR_N] * AM_TARGET_ENTRY) {
            send_error(a, AM_E_LENGTH, type, seq, (uint16_t)n);
            return;
        }
        if (a->lockstep || a->stream.state == AM_STREAM_OFF) {
            send_error(a, AM_E_STREAM, type, seq, 0);
            return;
        }
        stream_targets(a, seq, p);
        return;
    case AM_T_HEARTBEAT: {
        if (!expect_len(a, type, seq, n, 0))
            return;
        uint8_t b[AM_LEN_HEARTBEAT_ACK];
        am_put_u16(b + AM_OFF_HEARTBEAT_ACK_STATUS, status16(a));
        b[AM_OFF_HEARTBEAT_ACK_FAULT] = (uint8_t)c->safety_state.fault;
        b[AM_OFF_HEARTBEAT_ACK_RESERVED] = 0;
        am_put_u32(b + AM_OFF_HEARTBEAT_ACK_FRAMES_OK, a->frames_ok);
        am_put_u32(b + AM_OFF_HEARTBEAT_ACK_FRAMES_BAD, a->frames_bad);
        am_put_u32(b + AM_OFF_HEARTBEAT_ACK_PERIODS, c->safety_state.index);
        send(a, AM_T_HEARTBEAT_ACK, seq, b, sizeof b);
        return;
    }
    case AM_T_CLOSE:
        if (!expect_len(a, type, seq, n, 0))
            return;
        am_safety_close(&c->safety_state);
        send_status(a, AM_T_CLOSE_ACK, seq);
        return;
    case AM_T_STOP:
        if (!expect_len(a, type, seq, n, 0))
            return;
        am_safety_close(&c->safety_state);
        a->stream.state = AM_STREAM_OFF;
        a->out.command_v = c->configured ? c->safety.safe_cmd_v : AM_FAILSAFE_DEFAULT_V;
        send_status(a, AM_T_STOP_ACK, seq);
        c->configured = 0;
        a->stop_requested = 1;
        return;
    default:
        send_error(a, AM_E_UNKNOWN_TYPE, type, seq, 0);
        return;
    }
}

void am_app_rx_byte(am_app *a, uint8_t byte)
{
    int r = am_rx_push(&a->rx, byte);
    if (r == 0)
        return;
    if (r < 0) {
        a->frames_bad++;
        send_error(a, AM_E_TOO_LONG, 0, 0, 0);
        return;
    }
    uint8_t type;
    uint32_t seq;
    const uint8_t *p;
    size_t n;
    int rc = am_frame_decode(a->rx.buf, a->rx.n, a->scratch, &type, &seq, &p, &n);
    a->rx.n = 0;
    if (rc != AM_E_OK) {
        a->frames_bad++;
        send_error(a, (uint8_t)rc, 0, 0, 0);
        return;
    }
    a->frames_ok++;
    if (type != AM_T_HELLO && a->have_seq && seq != a->next_seq)
        a->seq_gap = 1;
    a->have_seq = 1;
    a->next_seq = seq + 1;
    am_safety_link_ok(&a->ctrl.safety_state);
    for (size_t i = 0; i < n; i++) /* the payload lives in scratch, which replies do not touch */
        a->payload[i] = p[i];
    handle(a, type, seq, a->payload, n);
}

void am_app_tick(am_app *a, uint32_t periods)
{
    am_control *c = &a->ctrl;
    if (!c->configured)
        return;
    am_safety_link_elapsed(&c->safety, &c->safety_state, periods);
    uint32_t f = c->safety_state.fault;
    if ((f == AM_FAULT_LINK_LOST || f == AM_FAULT_UNDERRUN) && !a->link_reported) {
        a->link_reported = 1;
        a->out.command_v = c->safety.safe_cmd_v;
        a->out.fault = f;
        a->out.status = am_control_status(c);
        send_error(a, AM_E_LINK_LOST, 0, 0, (uint16_t)c->safety_state.fault);
    }
}

double am_app_period(am_app *a, double measured_pa)
{
    am_control *c = &a->ctrl;
    if (a->stream.state == AM_STREAM_RUNNING) {
        am_safety_link_elapsed(&c->safety, &c->safety_state, 1);
        stream_period(a, measured_pa);
        return a->out.command_v;
    }
    if (a->stream.state == AM_STREAM_ARMED) {
        /* waiting for the prefill (the host may be opening its files): the fail-safe command, and the link
         * watchdog waits too - it starts with the stream, there is nothing to protect before */
        c->safety_state.since_frame = 0;
        a->out.command_v = c->configured ? c->safety.safe_cmd_v : AM_FAILSAFE_DEFAULT_V;
        a->out.status = am_control_status(c);
        a->out.fault = c->safety_state.fault;
        return a->out.command_v;
    }
    am_safety_link_elapsed(&c->safety, &c->safety_state, 1);
    am_control_step(c, a->latest.target_pa, measured_pa, a->latest.excitation_v, a->latest.ceiling_v, &a->out);
    return a->out.command_v;
}
