/* The FMI 2.0 logger (fmi2CallbackLogger, variadic): formats the FMU's message with its
 * arguments into a fixed buffer and passes the text to the host (fmu_host_log, Rust).
 * No allocation: an FMU may log from inside doStep on the real-time path. */
#include <stdarg.h>
#include <stdio.h>

void fmu_host_log(void *env, int status, const char *category, const char *text);

void fmu_host_logger(void *env, const char *instance, int status, const char *category,
                     const char *message, ...) {
    char text[1024];
    va_list args;
    (void)instance;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    fmu_host_log(env, status, category ? category : "", text);
}
