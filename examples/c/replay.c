/* Replay the commands of an earlier run from C: on each controller frame, send the command
 * that run's controller computed (its controller.csv). Against the same scenario in
 * lockstep it reproduces that run's trajectory digest bit for bit.
 *
 *     cc -std=c11 -I include examples/c/replay.c -L target/release -lhil_client \
 *        -Wl,-rpath,$PWD/target/release -o replay
 *     hil run --scenario case1 --out runA
 *     hil run --scenario case1 --controller external --out runB &
 *     ./replay runB runA/controller.csv
 */
#include <stdio.h>
#include <stdlib.h>
#include "hil_client.h"

typedef struct { uint64_t frame; double u[4]; } row;

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: replay RUN_DIR CONTROLLER_CSV\n");
        return 2;
    }
    FILE *f = fopen(argv[2], "r");
    if (!f) { perror(argv[2]); return 2; }
    size_t n = 0, cap = 4096;
    row *rows = malloc(cap * sizeof *rows);
    char line[512];
    if (!rows || !fgets(line, sizeof line, f)) { fprintf(stderr, "%s: empty\n", argv[2]); return 2; }
    double t;
    unsigned long long k;
    row r;
    while (fscanf(f, "%lf,%llu,%lf,%lf,%lf,%lf", &t, &k, &r.u[0], &r.u[1], &r.u[2], &r.u[3]) == 6) {
        r.frame = k;
        if (n == cap && !(rows = realloc(rows, (cap *= 2) * sizeof *rows))) return 2;
        rows[n++] = r;
    }
    fclose(f);

    hil_session *s;
    if (hil_attach(argv[1], "replay-c", &s) != 0) {
        fprintf(stderr, "replay: %s\n", hil_last_error());
        return 1;
    }
    hil_measurement m;
    size_t i = 0;
    int rc, status = 0;
    while ((rc = hil_next(s, &m)) == 1 && !m.is_final) {
        while (i < n && rows[i].frame < m.frame) i++;
        if (i == n || rows[i].frame != m.frame) {
            fprintf(stderr, "replay: %s has no command for frame %llu\n", argv[2], (unsigned long long)m.frame);
            status = 1;
            break;
        }
        if (hil_send(s, m.frame, rows[i].u) != 0) {
            fprintf(stderr, "replay: %s\n", hil_last_error());
            status = 1;
            break;
        }
    }
    if (rc < 0) {
        fprintf(stderr, "replay: %s\n", hil_last_error());
        status = 1;
    }
    hil_close(s);
    free(rows);
    return status;
}
