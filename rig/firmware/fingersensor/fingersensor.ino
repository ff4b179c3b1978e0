// fingersensor: samples the sensing strips (voltage dividers on A0..A2) at a fixed
// rate and streams one framed line per sample:
//
//   $<seq>,<t_us>,<adc0>,<adc1>,<adc2>*<XX>
//
// seq counts samples from 0 (wrapping at 2^32), t_us is the sample time in
// microseconds since boot (micros()), adcK are 10-bit readings, and XX is the XOR of
// every byte between '$' and '*' in two hex digits (as NMEA does). A header line
// "#fingersensor 1 rate_hz=<R> strips=<N>" comes first. The host detects dropped
// (seq gaps), corrupted (checksum) and out-of-order frames.

#ifndef SAMPLE_RATE_HZ
#define SAMPLE_RATE_HZ 500
#endif
#ifndef STRIPS
#define STRIPS 3
#endif
#ifndef BAUD
#define BAUD 500000
#endif

static const uint8_t PINS[] = {A0, A1, A2, A3, A4, A5};
static const unsigned long PERIOD_US = 1000000UL / SAMPLE_RATE_HZ;
static unsigned long next_us;
static uint32_t seq = 0;
static char line[64];

static uint8_t checksum(const char *s, uint8_t n) {
  uint8_t c = 0;
  for (uint8_t i = 0; i < n; i++) c ^= (uint8_t)s[i];
  return c;
}

void setup() {
  Serial.begin(BAUD);
  Serial.print(F("#fingersensor 1 rate_hz="));
  Serial.print(SAMPLE_RATE_HZ);
  Serial.print(F(" strips="));
  Serial.println(STRIPS);
  next_us = micros();
}

void loop() {
  // Wait for the next sample time; scheduling on the previous deadline keeps the
  // rate fixed even when printing takes a variable time.
  while ((long)(micros() - next_us) < 0) {
  }
  unsigned long t = next_us;
  next_us += PERIOD_US;
  int v[STRIPS];
  for (uint8_t k = 0; k < STRIPS; k++) v[k] = analogRead(PINS[k]);
  // Build the body with ultoa/itoa (no printf: it is large on an AVR).
  uint8_t n = 0;
  ultoa(seq, line + n, 10);
  n += strlen(line + n);
  line[n++] = ',';
  ultoa(t, line + n, 10);
  n += strlen(line + n);
  for (uint8_t k = 0; k < STRIPS; k++) {
    line[n++] = ',';
    itoa(v[k], line + n, 10);
    n += strlen(line + n);
  }
  uint8_t c = checksum(line, n);
  static const char HEX_DIGITS[] = "0123456789ABCDEF";
  Serial.write('$');
  Serial.write((const uint8_t *)line, n);
  Serial.write('*');
  Serial.write(HEX_DIGITS[c >> 4]);
  Serial.write(HEX_DIGITS[c & 15]);
  Serial.write('\n');
  seq++;
}
