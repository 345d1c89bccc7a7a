/*
 * main.c - `shigusa`, the offline command-line tool over core: the table
 * of commands (one file each in daemon/cli/), which drives both the
 * dispatch and the usage text.
 */
#include <stdio.h>
#include <string.h>

#include "cli.h"

#include "version.h"

#define VERSION SHG_VERSION

typedef struct {
    const char *name;
    int (*run)(int argc, char **argv);
    const char *args;    /* after the name in the usage line */
    const char *summary; /* a line of usage; "\n" continues it under itself */
} cli_command;

static const cli_command commands[] = {
    {"simulate", cli_simulate, "[--seed N] DIR",
     "write the simulated protocol corpus to DIR"},
    {"render", cli_render, "[OPTIONS] FILE",
     "draw frames of a recording as SVG"},
    {"convert", cli_convert, "--format F FILE",
     "convert a recording (json, bvh, txt) to json|csv|bvh"},
    {"import", cli_import, "INPUT -o FILE",
     "a BVH of any hand skeleton or glove rows, with a label\ntrack, as a recording (--map, --glove, --labels)"},
    {"inspect", cli_inspect, "FILE",
     "print a JSON summary of a recording or BVH file"},
    {"stats", cli_stats, "[--contact] FILE...",
     "print motion (or interpenetration) statistics"},
    {"train", cli_train, "--corpus DIR -o MODEL",
     "train a clustered trimotion model"},
    {"info", cli_info, "MODEL",
     "print a JSON description of a model"},
    {"synth", cli_synth, "-m MODEL LABELS...",
     "generate joint angles for a label sequence"},
    {"play", cli_play, "--vmc HOST:PORT -m MODEL LABELS...",
     "send a gesture live to a VMC (OSC) receiver"},
    {"motion", cli_motion, "-m MODEL",
     "measure a model's motion (dips, edges, limits, joins)"},
    {"export", cli_export, "--htsvoice MODEL",
     "write the model as an HTS voice for hts_engine_API"},
};
#define NCOMMANDS ((int)(sizeof commands / sizeof commands[0]))

static void usage_main(FILE *o)
{
    fprintf(o, "usage: shigusa COMMAND [OPTIONS] ...\n"
               "\n"
               "HMM-based hand-gesture synthesis: offline tools.\n"
               "\n"
               "commands:\n");
    for (int i = 0; i < NCOMMANDS; i++) {
        char left[64];
        snprintf(left, sizeof left, "%s %s", commands[i].name, commands[i].args);
        fprintf(o, "  %-27s ", left);
        for (const char *s = commands[i].summary; *s; s++) {
            fputc(*s, o);
            if (*s == '\n')
                fprintf(o, "%30s", "");
        }
        fputc('\n', o);
    }
    fprintf(o, "\n"
               "Run 'shigusa COMMAND --help' for a command's options.\n"
               "Exit status: 0 success, 1 failure, 2 usage error.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage_main(stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        usage_main(stdout);
        return 0;
    }
    if (!strcmp(cmd, "--version")) {
        printf("shigusa %s\n", VERSION);
        return 0;
    }
    for (int i = 0; i < NCOMMANDS; i++)
        if (!strcmp(cmd, commands[i].name))
            return commands[i].run(argc - 1, argv + 1);
    fprintf(stderr, "%s: unknown command '%s'\n", cli_prog, cmd);
    usage_main(stderr);
    return 2;
}
