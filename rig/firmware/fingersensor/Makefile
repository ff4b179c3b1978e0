# Build with Debian's AVR toolchain and Arduino core (no internet):  make
# The ELF lands in build-uno/fingersensor_.elf; run it with
#   simavr -m atmega328p -f 16000000 build-uno/fingersensor_.elf
BOARD_TAG = uno
MONITOR_BAUDRATE = 500000
CXXFLAGS_STD = -std=gnu++11
CPPFLAGS += -DDECIMAL_DIG=17 -DFLT_DECIMAL_DIG=9 -DDBL_DECIMAL_DIG=17
include /usr/share/arduino/Arduino.mk
