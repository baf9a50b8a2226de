/* Robustness of the protocol engine: random and mutated frames into am_app_rx_byte, built with
 * AddressSanitizer + UndefinedBehaviorSanitizer on the host (make fuzz). Checks that nothing reads
 * or writes out of bounds, that every output is a well-formed frame, and that the engine still
 * answers a HEARTBEAT afterwards. Usage: fuzz_app [iterations] [seed] */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../src/app.h"

static long running_replies;
static uint8_t out[1 << 16];
static size_t out_n;
static void sink(const uint8_t *d, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        if (out_n < sizeof out)
            out[out_n++] = d[i];
    }
}

static uint64_t rng_state;
static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 11);
}

/* every complete block the engine wrote must decode (COBS + CRC) */
static int check_output(void)
{
    am_rx rx;
    static uint8_t scratch[AM_RAW_MAX];
    am_rx_init(&rx);
    int frames = 0;
    for (size_t i = 0; i < out_n; i++) {
        int r = am_rx_push(&rx, out[i]);
        if (r < 0)
            return -1;
        if (r == 1) {
            uint8_t t;
            uint32_t s;
            const uint8_t *p;
            size_t n;
            if (am_frame_decode(rx.buf, rx.n, scratch, &t, &s, &p, &n) != AM_E_OK || !(t & 0x80))
                return -1;
            if (t == AM_T_EXCHANGE_REPLY && n == AM_LEN_EXCHANGE_REPLY && (am_get_u16(p + 24) & AM_STATUS_RUNNING))
                running_replies++;
            rx.n = 0;
            frames++;
        }
    }
    return frames;
}

static am_app app;

int main(int argc, char **argv)
{
    long iters = argc > 1 ? atol(argv[1]) : 20000;
    rng_state = argc > 2 ? strtoull(argv[2], NULL, 0) : 0x9E3779B97F4A7C15ull;
    am_app_init(&app, "fuzz", sink, 1);
    static uint8_t payload[AM_PAYLOAD_MAX + 16], wire[AM_WIRE_MAX + 64];
    static const uint8_t types[] = {AM_T_HELLO, AM_T_SETTINGS, AM_T_SET_STATE, AM_T_GET_STATE, AM_T_EXCHANGE,
                                    AM_T_HEARTBEAT, AM_T_CLOSE, AM_T_STOP, 0x55, 0x90};
    static const size_t lens[] = {AM_LEN_HELLO, AM_LEN_SETTINGS, AM_LEN_LAW_STATE, 0, AM_LEN_EXCHANGE, 0, 0, 0, 3, 27};
    long frames_out = 0;
    for (long it = 0; it < iters; it++) {
        out_n = 0;
        int k = (int)(rnd() % (sizeof types));
        if (rnd() % 2)
            k = 4; /* half of the frames are exchanges: the control path runs */
        else if ((k == 6 || k == 7) && rnd() % 8)
            k = 1; /* close and stop rarely, settings often */
        size_t n = lens[k];
        if (rnd() % 8 == 0)
            n = rnd() % AM_PAYLOAD_MAX; /* a wrong length */
        for (size_t i = 0; i < n; i++)
            payload[i] = (uint8_t)rnd();
        if (types[k] == AM_T_HELLO && rnd() % 2)
            am_put_u16(payload, AM_PROTOCOL_VERSION);
        if (types[k] == AM_T_SETTINGS && n == AM_LEN_SETTINGS && rnd() % 2) {
            /* sometimes valid settings with random values: counts and hash right */
            double law[AM_SETTINGS_N_LAW], safety[AM_SETTINGS_N_SAFETY];
            for (int i = 0; i < AM_SETTINGS_N_LAW; i++)
                law[i] = (double)(int32_t)rnd() / 65536.0;
            for (int i = 0; i < AM_SETTINGS_N_SAFETY; i++)
                safety[i] = (double)(int32_t)rnd() / 65536.0;
            law[3] = -1.0;                        /* umin < umax, dt > 0 */
            law[4] = 5.0;
            law[5] = (double)(rnd() % 3);
            law[14] = (double)(rnd() % 3);
            law[10] = 0.01;
            law[22] = 40e-6;
            safety[0] = (double)(rnd() % 2);      /* interlocks on or off */
            safety[1] = 1e9;                       /* limits that random readings rarely trip */
            safety[2] = 1e12;
            safety[8] = 1e9;
            safety[10] = 1e9;
            safety[13] = -10.0;                   /* a valid fail-safe */
            safety[15] = 20.0 / 65536.0;
            safety[16] = 10.0;
            safety[17] = (double)(rnd() % 1000);
            safety[18] = 1357.0;                   /* governor: valid resonances, dampings and plays */
            safety[19] = 1659.0;
            safety[20] = 0.21;
            safety[21] = 0.39;
            safety[22] = 0.0;
            safety[23] = 0.5;
            if (rnd() % 4 == 0) { /* anything a confused host could send, in any slot */
                uint64_t bitsv = ((uint64_t)rnd() << 32) | rnd();
                double any;
                memcpy(&any, &bitsv, 8);
                if (rnd() % 2)
                    law[rnd() % AM_SETTINGS_N_LAW] = any;
                else
                    safety[rnd() % AM_SETTINGS_N_SAFETY] = any;
            }
            am_encode_settings(law, safety, payload);
        }
        size_t w = am_frame_encode(types[k], (uint32_t)it, payload, n, wire, sizeof wire);
        if (w == 0) {
            w = rnd() % 64 + 1; /* raw garbage */
            for (size_t i = 0; i < w; i++)
                wire[i] = (uint8_t)rnd();
        }
        int mutations = rnd() % 4 == 0 ? (int)(rnd() % 4) : 0;
        for (int m = 0; m < mutations; m++)
            wire[rnd() % w] = (uint8_t)rnd();
        for (size_t i = 0; i < w; i++)
            am_app_rx_byte(&app, wire[i]);
        if (rnd() % 16 == 0)
            am_app_tick(&app, rnd() % 2000);
        int f = check_output();
        if (f < 0) {
            printf("FAIL: malformed output at iteration %ld\n", it);
            return 1;
        }
        frames_out += f;
    }
    /* still alive: a heartbeat gets its answer */
    out_n = 0;
    am_app_rx_byte(&app, 0); /* end any partial block */
    out_n = 0;
    size_t w = am_frame_encode(AM_T_HEARTBEAT, 0, NULL, 0, wire, sizeof wire);
    for (size_t i = 0; i < w; i++)
        am_app_rx_byte(&app, wire[i]);
    if (check_output() < 1) {
        printf("FAIL: no answer to a heartbeat after fuzzing\n");
        return 1;
    }
    printf("%ld iterations, %ld reply frames (%ld from a running controller), ok\n", iters, frames_out,
           running_replies);
    if (running_replies == 0) {
        printf("FAIL: the control path was never exercised\n");
        return 1;
    }
    return 0;
}
