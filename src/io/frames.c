/* frames.c - sweep frames as CSV that spreadsheets and pandas read. */
#include "io/frames.h"
#include "io/csv.h"
#include "kneeopt/status.h"

#include <string.h>

int ko_frames_write_csv(FILE *fp, const ko_model_class *cls,
                        const ko_frame *frames, size_t n)
{
    return ko_frames_write_csv_digits(fp, cls, frames, n, KO_FRAMES_DIGITS);
}

int ko_frames_write_csv_digits(FILE *fp, const ko_model_class *cls,
                               const ko_frame *frames, size_t n, int digits)
{
    ko_csv c;
    ko_csv_init(&c, fp, digits);
    ko_csv_row_begin(&c);
    ko_csv_field_str(&c, "theta");
    for (int i = 0; i < cls->nx; i++)
        ko_csv_field_str(&c, cls->x_names[i]);
    for (int j = 0; j < cls->nout_lead; j++)
        ko_csv_field_str(&c, cls->out_names[j]);
    ko_csv_field_str(&c, "residual");
    ko_csv_field_str(&c, "iterations");
    ko_csv_field_str(&c, "converged");
    ko_csv_field_str(&c, "reason");
    for (int j = cls->nout_lead; j < cls->nout; j++)
        ko_csv_field_str(&c, cls->out_names[j]);
    ko_csv_field_str(&c, "fold_theta");
    ko_csv_row_end(&c);
    for (size_t k = 0; k < n; k++) {
        const ko_frame *f = &frames[k];
        ko_csv_row_begin(&c);
        ko_csv_field_num(&c, f->theta, 0);
        for (int i = 0; i < cls->nx; i++)
            ko_csv_field_num(&c, f->x[i], 0);
        for (int j = 0; j < cls->nout_lead; j++)
            ko_csv_field_num(&c, f->out[j], 0);
        ko_csv_field_num(&c, f->residual, 3);
        ko_csv_field_int(&c, f->iterations);
        ko_csv_field_int(&c, f->converged);
        ko_csv_field_str(&c, ko_reason_token(f->reason));
        for (int j = cls->nout_lead; j < cls->nout; j++)
            ko_csv_field_num(&c, f->out[j], 0);
        ko_csv_field_num(&c, f->fold_theta, 0);
        ko_csv_row_end(&c);
    }
    return c.status;
}
