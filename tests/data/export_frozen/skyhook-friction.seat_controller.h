/* seat_controller.h: an exported seat-suspension controller (seat workbench).
 * controller 'skyhook', 2 states, double precision
 * Call seat_ctrl_step once every # s (500 Hz) with y = {seat_acc, stroke, floor_acc} in SI
 * (m/s^2, m); it returns the force command in N (positive pushes the seat frame up),
 * already clipped to the force limit.  Call seat_ctrl_reset before a run.
 * C99, no dynamic allocation, libc and libm only. */
#ifndef SEAT_CONTROLLER_H
#define SEAT_CONTROLLER_H

#define SEAT_CTRL_NY 3

extern const char *const seat_ctrl_measurements[SEAT_CTRL_NY];
extern const double seat_ctrl_sample_time_s;
void seat_ctrl_reset(void);
double seat_ctrl_step(const double y[SEAT_CTRL_NY]);   /* force command in N, saturated */
#define SEAT_CTRL_CALIBRATE_EMPTY (-1)      /* seat_ctrl_calibrate: n < 1 or rows == NULL */
#define SEAT_CTRL_CALIBRATE_NONFINITE (-2)  /* seat_ctrl_calibrate: a NaN or infinite value */
void seat_ctrl_set_offsets(const double offsets[SEAT_CTRL_NY]);  /* subtracted from y before every step */
int  seat_ctrl_calibrate(const double *rows, int n);             /* n samples at rest, row-major n x SEAT_CTRL_NY: sets the offsets; 0 or an error code */
unsigned long seat_ctrl_fault_count(void);                       /* steps whose y held a non-finite value */

#endif /* SEAT_CONTROLLER_H */
