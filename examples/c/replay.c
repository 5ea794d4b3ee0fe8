/* Replays a recorded log's errors through the learned controller, as a vehicle's control loop
 * would call it, and prints each step's three commands as the bits of the doubles (16 hex
 * digits each), so that a test can compare them with the Rust controller's bit for bit.
 *
 *   cc -O2 -I crates/dnnctl-ffi/include examples/c/replay.c target/release/libdnnctl_ffi.a \
 *      -lm -lpthread -ldl -o replay
 *   ./replay MODEL.json STEPS.csv frozen|online [SAVED_WEIGHTS.json]
 *
 * STEPS.csv is the steps.csv of `dnnctl evaluate --log LOG --open-loop`: per control step the
 * segment, the time and the heading-frame errors and error rates of the log. The history is
 * restarted where the segment changes (a dropout), as shadow mode does. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dnnctl.h"

static int fail(const char *what, DnnctlStatus status) {
    char message[1024];
    dnnctl_last_error(message, sizeof message);
    fprintf(stderr, "replay: %s failed (status %d): %s\n", what, (int)status, message);
    return 1;
}

static uint64_t bits(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

int main(int argc, char **argv) {
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: %s MODEL.json STEPS.csv frozen|online [SAVED.json]\n", argv[0]);
        return 2;
    }
    const char *settings = strcmp(argv[3], "frozen") == 0 ? "{\"mode\": \"frozen\"}"
                                                          : "{\"mode\": \"online\"}";
    DnnctlController *ctl = NULL;
    DnnctlStatus status = dnnctl_new(argv[1], settings, &ctl);
    if (status != DNNCTL_STATUS_OK) return fail("dnnctl_new", status);

    FILE *csv = fopen(argv[2], "r");
    if (!csv) {
        perror(argv[2]);
        dnnctl_free(ctl);
        return 1;
    }
    char line[4096];
    if (!fgets(line, sizeof line, csv)) { /* the header */
        fprintf(stderr, "replay: %s is empty\n", argv[2]);
        return 1;
    }
    long previous_segment = -1;
    unsigned long row = 1;
    while (fgets(line, sizeof line, csv)) {
        row++;
        long segment;
        double t_s, e[3], edot[3];
        if (sscanf(line, "%ld,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &segment, &t_s, &e[0], &e[1], &e[2],
                   &edot[0], &edot[1], &edot[2]) != 8) {
            fprintf(stderr, "replay: %s: row %lu: expected segment,t_s and six numbers\n",
                    argv[2], row);
            return 1;
        }
        if (previous_segment >= 0 && segment != previous_segment) dnnctl_restart(ctl);
        previous_segment = segment;
        DnnctlStep step;
        status = dnnctl_step_errors(ctl, e, edot, NULL, &step);
        if (status != DNNCTL_STATUS_OK) return fail("dnnctl_step_errors", status);
        printf("%016" PRIx64 " %016" PRIx64 " %016" PRIx64 "\n", bits(step.command[0]),
               bits(step.command[1]), bits(step.command[2]));
    }
    fclose(csv);

    DnnctlEvents events;
    dnnctl_events(ctl, &events);
    fprintf(stderr, "replay: %lu steps; nan_fallback %" PRIu64 ", rollback %" PRIu64
                    ", saturated %" PRIu64 "\n",
            row - 1, events.nan_fallback, events.rollback, events.saturated);
    if (argc == 5) {
        status = dnnctl_save_weights(ctl, argv[4]);
        if (status != DNNCTL_STATUS_OK) return fail("dnnctl_save_weights", status);
    }
    dnnctl_free(ctl);
    return 0;
}
