# Virtual NVH sensors on a plausible rear-axle housing for the Cheng & Lim gear set:
# two accelerometers and a microphone. Load it over the default parameters:
#
#   hypoid_dynamics waterfall --params params/axle_housing_sensors.yaml --torque 226 \
#       --from-rpm 600 --to-rpm 6000 --output sensor:acc_pinion
#   hypoid_dynamics node --ros-args --params-file params/axle_housing_sensors.yaml
#
# Every value below is [inferred], none is measured; how:
# - Modes: a banjo axle housing with its carrier, 10 modes from 0.17 to 7.8 kHz. The
#   frequencies follow the published pattern of such housings (vertical and lateral
#   bending of the axle tubes at 150–250 Hz, carrier torsion and "breathing" at
#   0.4–0.7 kHz, local carrier and cover modes from 1 kHz up); damping 2–3 % of
#   critical for a bolted cast/welded steel structure.
# - Mode shapes are mass-normalised, 1/√kg: global modes have modal masses of 30–60 kg
#   (|φ| ≈ 0.13–0.18 at their antinodes), local modes 3–10 kg (|φ| ≈ 0.3–0.55) but
#   small at points far from them. So the accelerance mass line above resonance is
#   |φ_o φ_i| ≈ 0.01–0.2 (m/s²)/N and its resonance peaks φ_o φ_i / (2ζ) ≈ 0.3–5,
#   the range measured on axle carriers.
# - The microphone is 1 m from the carrier: pressure per modal acceleration from a
#   compact radiator, p = ρ S a / (4π r), with ρ = 1.2 kg/m³ and a radiating area S of
#   0.02–0.15 m² per mode (large for the breathing and cover modes), times the mode
#   shape on that area: o_k ≈ 2e-4–3e-3 Pa·s²/(m·√kg).
# - Chain: 100 mV/g ICP accelerometers (0.0102 V/(m/s²), 3 mm/s² RMS broadband noise),
#   a 50 mV/Pa measurement microphone (0.2 mPa RMS noise, 20 dB SPL), 24-bit ±10 V ADC.
/**:
  ros__parameters:
    sensors:
      names: [acc_pinion, acc_gear, mic]
      acc_pinion:
        kind: accelerometer          # m/s²
        path: modal
        modal:
          #               tube-vert tube-lat torsion breath carrier-1 carrier-2 cover  nose  local  panel
          frequency_hz:   [172.0,   236.0,   418.0,  655.0,  1120.0,  1790.0,  2610.0, 3870.0, 5450.0, 7800.0]
          damping_ratio:  [0.030,   0.030,   0.025,  0.025,  0.020,   0.020,   0.020,  0.020,  0.020,  0.020]
          # 6 per mode, mode by mode: pinion bearing x, y, z (S1), gear bearing x, y, z (S2); 1/√kg
          input_participation: [
            0.020, 0.130, 0.010,   0.015, 0.150, 0.010,
            0.120, 0.015, 0.020,   0.140, 0.010, 0.030,
            0.050, 0.060, 0.090,   0.040, 0.050, 0.110,
            0.150, 0.080, 0.030,   0.160, 0.070, 0.050,
            0.300, 0.120, 0.080,   0.100, 0.050, 0.040,
            0.080, 0.280, 0.060,   0.060, 0.250, 0.050,
            0.040, 0.050, 0.060,   0.200, 0.150, 0.300,
            0.420, 0.200, 0.120,   0.030, 0.020, 0.030,
            0.100, 0.080, 0.350,   0.080, 0.060, 0.200,
            0.060, 0.050, 0.040,   0.250, 0.300, 0.150]
          # mode shape at the sensor in its measuring direction (vertical on the carrier nose), 1/√kg
          output_participation: [0.110, 0.020, 0.080, 0.140, 0.350, 0.120, 0.050, 0.550, 0.200, 0.080]
        sensitivity: 0.0102          # V/(m/s²) (100 mV/g)
        noise_rms: 0.003             # m/s², white to Nyquist
        adc_bits: 24
        adc_range: 10.0              # ± V
        mesh_orders: [1.0, 2.0, 3.0]
        shaft_orders: [1.0]
        window_revolutions: 1
      acc_gear:
        kind: accelerometer
        path: modal
        modal:
          frequency_hz:   [172.0,   236.0,   418.0,  655.0,  1120.0,  1790.0,  2610.0, 3870.0, 5450.0, 7800.0]
          damping_ratio:  [0.030,   0.030,   0.025,  0.025,  0.020,   0.020,   0.020,  0.020,  0.020,  0.020]
          input_participation: [
            0.020, 0.130, 0.010,   0.015, 0.150, 0.010,
            0.120, 0.015, 0.020,   0.140, 0.010, 0.030,
            0.050, 0.060, 0.090,   0.040, 0.050, 0.110,
            0.150, 0.080, 0.030,   0.160, 0.070, 0.050,
            0.300, 0.120, 0.080,   0.100, 0.050, 0.040,
            0.080, 0.280, 0.060,   0.060, 0.250, 0.050,
            0.040, 0.050, 0.060,   0.200, 0.150, 0.300,
            0.420, 0.200, 0.120,   0.030, 0.020, 0.030,
            0.100, 0.080, 0.350,   0.080, 0.060, 0.200,
            0.060, 0.050, 0.040,   0.250, 0.300, 0.150]
          # lateral, on the housing beside the differential (gear) bearing
          output_participation: [0.030, 0.150, 0.100, 0.160, 0.060, 0.220, 0.300, 0.040, 0.180, 0.350]
        sensitivity: 0.0102
        noise_rms: 0.003
        adc_bits: 24
        adc_range: 10.0
      mic:
        kind: microphone             # Pa
        path: modal
        modal:
          frequency_hz:   [172.0,   236.0,   418.0,  655.0,  1120.0,  1790.0,  2610.0, 3870.0, 5450.0, 7800.0]
          damping_ratio:  [0.030,   0.030,   0.025,  0.025,  0.020,   0.020,   0.020,  0.020,  0.020,  0.020]
          input_participation: [
            0.020, 0.130, 0.010,   0.015, 0.150, 0.010,
            0.120, 0.015, 0.020,   0.140, 0.010, 0.030,
            0.050, 0.060, 0.090,   0.040, 0.050, 0.110,
            0.150, 0.080, 0.030,   0.160, 0.070, 0.050,
            0.300, 0.120, 0.080,   0.100, 0.050, 0.040,
            0.080, 0.280, 0.060,   0.060, 0.250, 0.050,
            0.040, 0.050, 0.060,   0.200, 0.150, 0.300,
            0.420, 0.200, 0.120,   0.030, 0.020, 0.030,
            0.100, 0.080, 0.350,   0.080, 0.060, 0.200,
            0.060, 0.050, 0.040,   0.250, 0.300, 0.150]
          # pressure at 1 m per modal acceleration, Pa·s²/(m·√kg)
          output_participation: [2.0e-4, 3.0e-4, 6.0e-4, 3.0e-3, 1.2e-3, 9.0e-4, 2.5e-3, 8.0e-4, 6.0e-4, 4.0e-4]
        sensitivity: 0.05            # V/Pa (50 mV/Pa)
        noise_rms: 2.0e-4            # Pa (20 dB re 20 µPa)
        adc_bits: 24
        adc_range: 10.0
