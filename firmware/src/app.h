/* The firmware's protocol engine, common to every board: frames in, control periods, frames out.
 * The HAL feeds received bytes (am_app_rx_byte), the elapsed time (am_app_tick) and, on a board
 * with its own converters, the timer's periods (am_app_period). */
#ifndef AM_APP_H
#define AM_APP_H

#include "control.h"
#include "protocol.h"

typedef void (*am_write_fn)(const uint8_t *data, size_t n);

typedef struct {
    am_control ctrl;
    am_rx rx;
    uint8_t scratch[AM_RAW_MAX];
    uint8_t payload[AM_PAYLOAD_MAX];
    uint8_t tx[AM_WIRE_MAX];
    am_write_fn write;
    const char *board;
    int lockstep;          /* 1 (PIL): an EXCHANGE frame runs one control period */
    uint32_t next_seq;     /* expected seq of the next host frame */
    int have_seq;
    int seq_gap;           /* reported in the next reply's status, then cleared */
    uint32_t frames_ok, frames_bad;
    int stop_requested;    /* a STOP was acknowledged */
    int link_reported;
    am_exchange latest;    /* board mode: the setpoints the timer's periods use */
    am_control_out out;    /* the last period's result */
} am_app;

#ifndef AM_BUILD_ID
#define AM_BUILD_ID "unknown"
#endif

void am_app_init(am_app *a, const char *board, am_write_fn write, int lockstep);
void am_app_send_banner(am_app *a, uint32_t seq);
void am_app_rx_byte(am_app *a, uint8_t byte);
/* `periods` control periods of wall time passed (the link watchdog's clock). */
void am_app_tick(am_app *a, uint32_t periods);
/* Board mode: one timer period with the measured pressure from the ADC; returns the DAC command (V). */
double am_app_period(am_app *a, double measured_pa);

#endif
