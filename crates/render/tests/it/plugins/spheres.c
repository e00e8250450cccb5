/* A DynamicLoad plugin for the tests: "n radius log" makes n spheres in a
 * row from x = -1 to 1; the first half at once (orange, with a varying Cs
 * on each), the second half through a nested RiProcedural of its own
 * (green), and a square behind them. Every Subdivide and Free call is
 * logged to the file "log". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <ri.h>

typedef struct {
    int first, last, n;
    float radius;
    char log[512];
} Row;

static void note(const Row *row, const char *what, float detail) {
    FILE *f = fopen(row->log, "a");
    if (f) {
        fprintf(f, "%s %d-%d %g\n", what, row->first, row->last, detail);
        fclose(f);
    }
}

static float centre(const Row *row, int i) { return -1.0f + 2.0f * ((float)i + 0.5f) / (float)row->n; }

RtPointer ConvertParameters(RtString params) {
    Row *row = calloc(1, sizeof(Row));
    if (!row || sscanf(params, "%d %f %511s", &row->n, &row->radius, row->log) != 3) {
        free(row);
        return NULL;
    }
    row->first = 0;
    row->last = row->n / 2;
    return row;
}

static RtVoid FreeRow(RtPointer data) {
    note((Row *)data, "free", 0);
    free(data);
}

static RtVoid SubdivideSecondHalf(RtPointer data, RtFloat detail) {
    Row *row = (Row *)data;
    note(row, "subdivide", detail);
    RtColor green = {0.25f, 1.0f, 0.5f};
    RiColor(green);
    for (int i = row->first; i < row->last; i++) {
        RiTransformBegin();
        RiTranslate(centre(row, i), 0, 0);
        RiSphere(row->radius, -row->radius, row->radius, 300, RI_NULL);
        RiTransformEnd();
    }
}

RtVoid Subdivide(RtPointer data, RtFloat detail) {
    Row *row = (Row *)data;
    if (!row) return;
    note(row, "subdivide", detail);
    RiAttributeBegin();
    RtColor orange = {1.0f, 0.5f, 0.25f};
    RiColor(orange);
    RtColor cs[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
    for (int i = row->first; i < row->last; i++) {
        RiTransformBegin();
        RiTranslate(centre(row, i), 0, 0);
        RiSphere(row->radius, -row->radius, row->radius, 360, "varying color Cs", (RtPointer)cs, RI_NULL);
        RiTransformEnd();
    }
    RiAttributeEnd();
    Row *rest = malloc(sizeof(Row));
    if (rest) {
        *rest = *row;
        rest->first = row->last;
        rest->last = row->n;
        RtBound b = {0, 1.0f + row->radius, -row->radius, row->radius, -row->radius, row->radius};
        RiProcedural(rest, b, SubdivideSecondHalf, FreeRow);
    }
    RtPoint square[4] = {{-1.5f, -1, 1}, {1.5f, -1, 1}, {1.5f, 1, 1}, {-1.5f, 1, 1}};
    RtFloat grey = 0.5f;
    RiDeclare("grey", "uniform float");
    RiPolygon(4, RI_P, (RtPointer)square, "grey", (RtPointer)&grey, RI_NULL);
}

RtVoid Free(RtPointer data) {
    if (data) FreeRow(data);
}
