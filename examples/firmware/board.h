/* What the firmware needs from its board (startup.c): text out, an exit with a status. */
#ifndef FIRMWARE_BOARD_H
#define FIRMWARE_BOARD_H

/* write a NUL-terminated text to the console (semihosting SYS_WRITE0) */
void board_write(const char *text);

/* stop with a status (0: success), through semihosting SYS_EXIT */
void board_exit(int status) __attribute__((noreturn));

#endif
