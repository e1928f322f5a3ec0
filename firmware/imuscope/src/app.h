// Entry points the sketch calls: one implementation per mode (app_stream.cpp, app_quaternion_lines.cpp).
#ifndef IMUSCOPE_APP_H
#define IMUSCOPE_APP_H

void app_setup();
void app_loop();

#endif
