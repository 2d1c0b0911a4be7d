<?xml version="1.0" encoding="UTF-8"?>
<aem id="CCSDS_AEM_VERS" version="1.0">
  <header>
    <COMMENT>Euler angles (degrees) in the 3-1-2 sequence, after the ADM 1.0 annex example.</COMMENT>
    <CREATION_DATE>2008-071T17:09:49</CREATION_DATE>
    <ORIGINATOR>RAFFAELLO-CONFORMANCE</ORIGINATOR>
  </header>
  <body>
    <segment>
      <metadata>
        <OBJECT_NAME>PROBE</OBJECT_NAME>
        <CENTER_NAME>EARTH</CENTER_NAME>
        <REF_FRAME_A>EME2000</REF_FRAME_A>
        <REF_FRAME_B>SC_BODY_1</REF_FRAME_B>
        <ATTITUDE_DIR>A2B</ATTITUDE_DIR>
        <TIME_SYSTEM>UTC</TIME_SYSTEM>
        <START_TIME>1996-11-28T21:29:07.2555</START_TIME>
        <STOP_TIME>1996-11-28T22:29:07.2555</STOP_TIME>
        <ATTITUDE_TYPE>EULER_ANGLE</ATTITUDE_TYPE>
        <EULER_ROT_SEQ>312</EULER_ROT_SEQ>
        <INTERPOLATION_METHOD>LINEAR</INTERPOLATION_METHOD>
        <INTERPOLATION_DEGREE>1</INTERPOLATION_DEGREE>
      </metadata>
      <data>
        <attitudeState>
          <eulerAngle>
            <EPOCH>1996-11-28T21:29:07.2555</EPOCH>
            <rotationAngles>
              <rotation1 angle="Z_ANGLE" units="deg">35.45409</rotation1>
              <rotation2 angle="X_ANGLE" units="deg">-15.74726</rotation2>
              <rotation3 angle="Y_ANGLE" units="deg">11.22029</rotation3>
            </rotationAngles>
          </eulerAngle>
        </attitudeState>
        <attitudeState>
          <eulerAngle>
            <EPOCH>1996-11-28T21:59:07.2555</EPOCH>
            <rotationAngles>
              <rotation1 angle="Z_ANGLE" units="deg">36.45409</rotation1>
              <rotation2 angle="X_ANGLE" units="deg">-15.74726</rotation2>
              <rotation3 angle="Y_ANGLE" units="deg">11.22029</rotation3>
            </rotationAngles>
          </eulerAngle>
        </attitudeState>
        <attitudeState>
          <eulerAngle>
            <EPOCH>1996-11-28T22:29:07.2555</EPOCH>
            <rotationAngles>
              <rotation1 angle="Z_ANGLE" units="deg">37.45409</rotation1>
              <rotation2 angle="X_ANGLE" units="deg">-15.74726</rotation2>
              <rotation3 angle="Y_ANGLE" units="deg">11.22029</rotation3>
            </rotationAngles>
          </eulerAngle>
        </attitudeState>
      </data>
    </segment>
  </body>
</aem>
