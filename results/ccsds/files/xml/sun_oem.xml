<?xml version="1.0" encoding="UTF-8"?>
<oem id="CCSDS_OEM_VERS" version="3.0">
  <header>
    <COMMENT>Sun OEM: written by ccsds-ndm for raffaello's outside check</COMMENT>
    <CREATION_DATE>2026-04-14T08:00:00.000</CREATION_DATE>
    <ORIGINATOR>RAFFAELLO CCSDS-NDM CHECK</ORIGINATOR>
    <MESSAGE_ID>RCHK-SUN-OEM-0001</MESSAGE_ID>
  </header>
  <body>
    <segment>
      <metadata>
        <COMMENT>Sun relative to the asteroid centre (planetary ephemeris, TDB)</COMMENT>
        <OBJECT_NAME>SUN</OBJECT_NAME>
        <OBJECT_ID>SUN</OBJECT_ID>
        <CENTER_NAME>ASTEROID-X250</CENTER_NAME>
        <REF_FRAME>EME2000</REF_FRAME>
        <TIME_SYSTEM>TDB</TIME_SYSTEM>
        <START_TIME>2026-04-14T09:00:00.000</START_TIME>
        <STOP_TIME>2026-04-14T09:50:00.000</STOP_TIME>
        <INTERPOLATION>LAGRANGE</INTERPOLATION>
        <INTERPOLATION_DEGREE>5</INTERPOLATION_DEGREE>
      </metadata>
      <data>
        <stateVector>
          <EPOCH>2026-04-14T09:00:00.000</EPOCH>
          <X units="km">-98868156.88924044</X>
          <Y units="km">129427405.38227837</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:10:00.000</EPOCH>
          <X units="km">-98854329.61371183</X>
          <Y units="km">129437967.88441828</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:20:00.000</EPOCH>
          <X units="km">-98840502.33818321</X>
          <Y units="km">129448530.3865582</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:30:00.000</EPOCH>
          <X units="km">-98826675.0626546</X>
          <Y units="km">129459092.88869812</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:40:00.000</EPOCH>
          <X units="km">-98812847.78712597</X>
          <Y units="km">129469655.39083803</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
        <stateVector>
          <EPOCH>2026-04-14T09:50:00.000</EPOCH>
          <X units="km">-98799020.51159737</X>
          <Y units="km">129480217.89297794</Y>
          <Z units="km">75499319.80632906</Z>
          <X_DOT units="km/s">23.04545921436107</X_DOT>
          <Y_DOT units="km/s">17.604170233192487</Y_DOT>
          <Z_DOT units="km/s">-0.0</Z_DOT>
        </stateVector>
      </data>
    </segment>
  </body>
</oem>
