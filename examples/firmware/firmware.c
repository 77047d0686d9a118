/* A 1 kHz control loop that uses the generated float step for state prediction (scene embedded).
 *
 * Every tick: predict the state one period ahead with embedded_f32_step (through any knee impact in the
 * period), then correct the prediction with the measured joint angles (a fixed-gain observer), then compute
 * the hip and knee torques. On the host (`make host`) a plant -- the same step at 0.1 ms -- stands in for the
 * leg, and the program prints the worst prediction error; on a Cortex-M4F (`make m4`) the tick would be
 * driven by SysTick and the sensors read in read_angles(). */
#include "embedded_f32_step.h"

#define PERIOD 1e-3f   /* s: 1 kHz */
#define GAIN 0.5f      /* observer gain on the angle innovation */

typedef struct {
    embedded_f32_step_params params;
    float x_hat[4];        /* predicted state theta1, theta2 [rad], omega1, omega2 [rad/s] */
    float u[2];            /* hip, knee torque [N m] */
    embedded_f32_step_info info;
} controller;

void controller_init(controller *c, const float x0[4]);
void controller_tick(controller *c, const float angles[2]);

void controller_init(controller *c, const float x0[4])
{
    int i;
    embedded_f32_step_params_default(&c->params);
    for (i = 0; i < 4; ++i) c->x_hat[i] = x0[i];
    c->u[0] = c->u[1] = 0.0f;
}

/* one tick: correct with the angles measured now, then predict the state at the next tick */
void controller_tick(controller *c, const float angles[2])
{
    const float e1 = angles[0] - c->x_hat[0], e2 = angles[1] - c->x_hat[1];
    c->x_hat[0] += GAIN * e1;
    c->x_hat[1] += GAIN * e2;
    c->x_hat[2] += GAIN * e1 / PERIOD * 0.1f;
    c->x_hat[3] += GAIN * e2 / PERIOD * 0.1f;
    c->u[0] = 0.0f;   /* a passive leg: the example predicts, it does not control */
    c->u[1] = 0.0f;
    embedded_f32_step(&c->params, c->x_hat, c->u, PERIOD, c->x_hat, &c->info);
}

#ifdef HOST
#include <math.h>
#include <stdio.h>

int main(void)
{
    controller c;
    float plant[4] = {-0.5f, -1.2f, 0.0f, 0.0f}, worst = 0.0f;
    embedded_f32_step_params plant_params;
    embedded_f32_step_info info;
    int k, j, impacts = 0;
    controller_init(&c, plant);
    embedded_f32_step_params_default(&plant_params);
    for (k = 0; k < 2000; ++k) {   /* 2 s */
        float angles[2], err;
        for (j = 0; j < 10; ++j) {
            embedded_f32_step(&plant_params, plant, c.u, PERIOD / 10.0f, plant, &info);
            impacts += info.impacts;
        }
        angles[0] = plant[0];
        angles[1] = plant[1];
        err = fabsf(c.x_hat[0] - plant[0]) + fabsf(c.x_hat[1] - plant[1]);
        if (err > worst) worst = err;
        controller_tick(&c, angles);
    }
    printf("2000 ticks, %d plant impacts, worst one-tick prediction error %.3g rad\n", impacts, (double)worst);
    return worst < 1e-3f ? 0 : 1;
}
#else
/* the board: SysTick at 1 kHz sets tick; read_angles() reads the encoders */
static volatile int tick;
void SysTick_Handler(void);
void SysTick_Handler(void) { tick = 1; }
static void read_angles(float angles[2]) { angles[0] = -1.0f; angles[1] = -1.0f; }

int main(void)
{
    static controller c;
    const float x0[4] = {-1.0f, -1.0f, 0.0f, 0.0f};
    controller_init(&c, x0);
    for (;;) {
        float angles[2];
        while (!tick) {}
        tick = 0;
        read_angles(angles);
        controller_tick(&c, angles);
    }
}
#endif
