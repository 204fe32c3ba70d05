/* Every gearwatch subcommand, one file each (tools/cmd_NAME.c). */
#ifndef GW_COMMANDS_H
#define GW_COMMANDS_H

int gw_cmd_kinematics(int argc, char **argv);
int gw_cmd_analyze(int argc, char **argv);
int gw_cmd_subscribe(int argc, char **argv);
int gw_cmd_signatures(int argc, char **argv);
int gw_cmd_simulate(int argc, char **argv);
int gw_cmd_modes(int argc, char **argv);
int gw_cmd_baseline(int argc, char **argv);
int gw_cmd_diagnose(int argc, char **argv);
int gw_cmd_ctl(int argc, char **argv);
int gw_cmd_plot(int argc, char **argv);
int gw_cmd_top(int argc, char **argv);
int gw_cmd_keygen(int argc, char **argv);
int gw_cmd_compare(int argc, char **argv);
int gw_cmd_web(int argc, char **argv);
int gw_cmd_history(int argc, char **argv);
int gw_cmd_bridge(int argc, char **argv);

#endif
