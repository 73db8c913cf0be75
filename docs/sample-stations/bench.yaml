# A real bench: two В7-78/1 voltmeters on USB–RS-232 adapters, the platform drive and the SA1 relay
# module on one Modbus TCP gateway, and the instruments the operator reads by hand. The other links
# the drivers speak are shown commented out: a voltmeter on its LAN socket or through VISA, and the
# Modbus units on an RS-485 line (Modbus RTU) instead of the gateway.
# See docs/instruments.md for every key. Check it with:  npo instruments check --station bench.yaml
station_id: bench-1            # this bench's name in the laboratory, recorded with every run
decision_rule: simple          # simple | guarded acceptance (ILAC-G8): docs/procedures.md#limits-and-decision-rules
site:
  name: Laboratory 12
  latitude_deg: 55.75          # φ0, degrees, positive North
  height_m: 150                # used by gravity: wgs84 only
  gravity: seed                # seed | wgs84 | a value in m/s² (e.g. 9.81563 from a gravimetric survey)
  lang: ru                     # language of the operator's prompts: ru | en
  calibration_validity_days: 90  # stage 3 takes the device's stage-1 calibration only this fresh (or an override)
  drift_limits:                # what the calibration history flags as drift
    zero_v: 0.005              # a zero offset that moved more than 5 mV since the last calibration
    scale_relative: 0.002      # a scale factor that moved more than 0.2 %

instruments:
  voltmeter_x:                 # accelerometer X / ДУС channel X, through SA1
    driver: scpi_dmm
    port: /dev/ttyUSB0         # any pyserial URL: a device, socket://host:port, rfc2217://…
    baudrate: 9600             # as set on the instrument's RS-232 menu
    parity: N                  # N (8 data bits), E or O (7 data bits)
    stopbits: 2                # fixed at 2 on the 34401A
    timeout_s: 2.0
    range_v: 10
    nplc: 1
    serial: "В7-78/1 №10457"
    calibration_due: 2027-03-31
  voltmeter_y:                 # accelerometer Y / ДУС channel Y
    driver: scpi_dmm
    port: /dev/ttyUSB1
    baudrate: 9600
    reading_memory: 512        # readings on external trigger (the Ext Trig BNC, wired to the drive's sampling output)
    serial: "В7-78/1 №10458"
    calibration_due: 2027-03-31
  # voltmeter_y: {driver: scpi_dmm, host: 192.168.10.31, port: 5025, reading_memory: 10000}  # a 34461A on its LAN socket
  # voltmeter_y: {driver: scpi_dmm, resource: "TCPIP::192.168.10.31::5025::SOCKET"} # through VISA
  # voltmeter_y: {driver: scpi_dmm, resource: "GPIB0::22::INSTR", visa_library: ""} # the lab's VISA
  sa1:                         # the a/ω switch: coil 0 of the relay module
    driver: modbus_relay
    host: 192.168.10.20        # the Modbus TCP gateway
    port: 502
    unit: 2
    coil: 0
    omega_when_coil_on: true   # wiring: an energised coil selects «ω»
    serial: "MR-8 0001931"
    calibration_due: 2026-12-15
  platform:                    # the rotating platform's drive
    driver: modbus_platform
    host: 192.168.10.20
    port: 502
    unit: 1
    timeout_s: 1.0
    poll_interval_s: 0.05
    stall_timeout_s: 10
    settle_s: 0.5
    serial: "ПП-2 №0173"
    calibration_due: 2027-01-31
  # On Modbus RTU, both units on one RS-485 pair (one USB–RS-485 adapter), the same line settings:
  # sa1:      {driver: modbus_relay, port: /dev/ttyUSB2, baudrate: 19200, parity: E, stopbits: 1, unit: 2}
  # platform: {driver: modbus_platform, port: /dev/ttyUSB2, baudrate: 19200, parity: E, stopbits: 1, unit: 1}
  gyrocompass: {driver: manual_gyrocompass, mirror_offset_deg: 90, accuracy_arcsec: 10,
                serial: "1Г17 №0412", calibration_due: 2026-09-30}
  stand: {driver: manual_stand, psi_resolution_arcmin: 3, tilt_resolution_arcmin: 1, serial: "КПА-5 №27"}
  quadrant: {driver: manual_quadrant, accuracy_arcsec: 10, serial: "КО-10 №3381", calibration_due: 2026-10-31}
  dividing_head: {driver: manual_dividing_head, accuracy_arcsec: 30, serial: "ОДГ-5 №118"}
  dus_conditions: {driver: manual_conditions}
  trims: {driver: manual_trims}
