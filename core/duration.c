/* duration.c - default, speed-scaled and targeted state durations. */
#include "duration.h"

#include <math.h>

int shg_dur_default(const double *mean, int n, int *d)
{
    int sum = 0;
    for (int i = 0; i < n; i++) {
        double v = mean[i] + 0.5;
        d[i] = v < 1.0 ? 1 : (int)v;
        sum += d[i];
    }
    return sum;
}

int shg_dur_target(const double *mean, const double *var, int n, double frames, int *d)
{
    int L = frames + 0.5 < 1.0 ? 1 : (int)(frames + 0.5);
    if (L <= n) {
        for (int i = 0; i < n; i++)
            d[i] = 1;
        return n;
    }
    double sm = 0, sv = 0;
    for (int i = 0; i < n; i++) {
        sm += mean[i];
        sv += var[i];
    }
    double rho = (L - sm) / sv;
    int sum = 0;
    for (int i = 0; i < n; i++) {
        double v = mean[i] + rho * var[i] + 0.5;
        d[i] = v < 1.0 ? 1 : (int)v;
        sum += d[i];
    }
    while (sum != L) {
        int j = -1;
        double best = 0;
        int grow = L > sum;
        for (int i = 0; i < n; i++) {
            if (!grow && d[i] <= 1)
                continue;
            double cand = fabs(rho - ((double)d[i] + (grow ? 1 : -1) - mean[i]) / var[i]);
            if (j < 0 || best > cand) {
                j = i;
                best = cand;
            }
        }
        d[j] += grow ? 1 : -1;
        sum += grow ? 1 : -1;
    }
    return L;
}

void shg_dur_fit(const double *mean, const double *var, int n, int L, const int *prio, int *d)
{
    if (L >= n) {
        shg_dur_target(mean, var, n, L, d);
        return;
    }
    for (int i = 0; i < n; i++)
        d[i] = 0;
    for (int i = 0; i < L; i++)
        d[prio[i]] = 1;
}
