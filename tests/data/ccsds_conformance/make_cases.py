#!/usr/bin/env python3
"""Write the broken variants (invalid/, refused/) of the valid conformance files and cases.toml.

Each variant is one valid file with one edit. The expected line is where the edit lands
(`at`: the first line of the edited file containing that text, after the `nth` match), or the
line of the block that lacks a mandatory keyword. Run from this folder: python3 make_cases.py
"""
import os

VALID = {
    "oem": ["v1_annex.oem", "v2_accel_cov.oem", "v2_overlap.oem", "v3_header.oem",
            "v2_mixed_frames.oem", "v2_leap_second.oem", "v2_two_states_tdb.oem", "v2_duplicate_records.oem"],
    "aem": ["v1_quaternion_annex.aem", "v1_quaternion_first_b2a.aem", "v1_quaternion_derivative.aem",
            "v1_quaternion_rate.aem", "v1_euler.aem", "v1_euler_rate.aem", "v2_quaternion.aem",
            "v2_quaternion_angvel.aem", "v2_euler_derivative.aem", "v2_overlap.aem",
            # written by make_missions.py
            "v2_spin.aem", "v1_spin.aem", "v1_spin_nutation.aem", "v2_spin_nutation.aem",
            "v2_spin_nutation_mom.aem"],
    # NDM/XML: written by make_xml.py, and the NDM/XML standard's annex examples G2 and G3
    "xml": ["oem_v1_annex.xml", "oem_v2_accel_cov.xml", "aem_v1_quaternion_annex.xml",
            "aem_v1_quaternion_first_b2a.xml", "aem_v2_quaternion.xml", "aem_v1_euler.xml",
            "aem_v2_spin_nutation.xml", "aem_v2_spin_nutation_mom.xml", "aem_annex_g2_spin.xml",
            "aem_annex_g3_euler_rate.xml"],
}

# (name, kind, base, edit, at (text on the expected line), nth match of `at`, field, why)
# edit: ("replace", old, new) | ("delete", text) | ("after", text, new_line)
CASES = [
    # ---- OEM: mandatory keywords
    ("oem_missing_object_id", "invalid", "v1_annex.oem", ("delete", "OBJECT_ID"), "META_START", 1, "OBJECT_ID", "mandatory META keyword missing"),
    ("oem_missing_originator", "invalid", "v2_accel_cov.oem", ("delete", "ORIGINATOR"), "CCSDS_OEM_VERS", 1, "ORIGINATOR", "mandatory header keyword missing"),
    ("oem_missing_creation_date", "invalid", "v3_header.oem", ("delete", "CREATION_DATE"), "CCSDS_OEM_VERS", 1, "CREATION_DATE", "mandatory header keyword missing"),
    ("oem_missing_start_time", "invalid", "v2_overlap.oem", ("replace", "START_TIME = 2025-03-01T00:10:00\n", ""), "META_START", 2, "START_TIME", "mandatory keyword missing in the second segment"),
    ("oem_missing_stop_time", "invalid", "v1_annex.oem", ("delete", "STOP_TIME = 1996-12-28T21:28"), "META_START", 1, "STOP_TIME", "mandatory META keyword missing"),
    ("oem_missing_object_name", "invalid", "v2_leap_second.oem", ("delete", "OBJECT_NAME"), "META_START", 1, "OBJECT_NAME", "mandatory META keyword missing"),
    ("oem_missing_center_name", "invalid", "v2_two_states_tdb.oem", ("delete", "CENTER_NAME"), "META_START", 1, "CENTER_NAME", "CENTER_NAME is mandatory in an OEM"),
    # ---- OEM: unknown and version keywords
    ("oem_misspelt_useable", "invalid", "v1_annex.oem", ("replace", "USEABLE_START_TIME = 1996-12-18", "USABLE_START_TIME = 1996-12-18"), "USABLE_START_TIME", 1, "USABLE_START_TIME", "unknown META keyword (misspelt)"),
    ("oem_unknown_header_key", "invalid", "v2_overlap.oem", ("after", "ORIGINATOR", "ORIGINATOR_ID = X"), "ORIGINATOR_ID", 1, "ORIGINATOR_ID", "unknown header keyword"),
    ("oem_lowercase_key", "invalid", "v2_leap_second.oem", ("after", "STOP_TIME", "interpolation = HERMITE"), "interpolation", 1, "interpolation", "keywords are upper case"),
    ("oem_v1_ref_frame_epoch", "invalid", "v1_annex.oem", ("after", "REF_FRAME = EME2000", "REF_FRAME_EPOCH = 2000-01-01T12:00:00"), "REF_FRAME_EPOCH", 1, "REF_FRAME_EPOCH", "REF_FRAME_EPOCH is an ODM 2.0 keyword"),
    ("oem_v2_message_id", "invalid", "v2_accel_cov.oem", ("after", "ORIGINATOR", "MESSAGE_ID = 1"), "MESSAGE_ID", 1, "MESSAGE_ID", "MESSAGE_ID is an ODM 3.0 keyword"),
    ("oem_repeated_keyword", "invalid", "v2_overlap.oem", ("after", "REF_FRAME = EME2000", "REF_FRAME = EME2000"), "REF_FRAME = EME2000", 2, "REF_FRAME", "a keyword given twice"),
    ("oem_bad_version", "invalid", "v2_overlap.oem", ("replace", "CCSDS_OEM_VERS = 2.0", "CCSDS_OEM_VERS = 4.0"), "CCSDS_OEM_VERS", 1, "CCSDS_OEM_VERS", "no ODM version 4"),
    ("oem_empty_value", "invalid", "v2_overlap.oem", ("replace", "OBJECT_ID = 2025-999A", "OBJECT_ID ="), "OBJECT_ID =", 1, "OBJECT_ID", "empty value"),
    # ---- OEM: data and structure
    ("oem_v1_accelerations", "invalid", "v1_annex.oem", ("replace", "-2.49586 -1.04195", "-2.49586 -1.04195 0.0 0.0 0.0"), "-1.04195 0.0", 1, "DATA", "accelerations are ODM 2.0"),
    ("oem_six_fields", "invalid", "v2_overlap.oem", ("replace", "1.0 0.030 0.0 0.0 0.0001 0.0", "1.0 0.030 0.0 0.0 0.0001"), "2025-03-01T00:05:00", 1, "DATA", "a state with 5 numbers"),
    ("oem_bad_number", "invalid", "v3_header.oem", ("replace", "463.486", "463.4.86"), "463.4.86", 1, "Y", "not a number"),
    ("oem_unsorted", "invalid", "v2_overlap.oem", ("replace", "2025-03-01T00:15:00 1.0 0.090", "2025-03-01T00:04:00 1.0 0.090"), "2025-03-01T00:04:00", 1, "EPOCH", "epochs must increase inside a segment"),
    ("oem_bad_epoch", "invalid", "v1_annex.oem", ("replace", "1996-12-18T12:01:00.331", "1996-12-32T12:01:00.331"), "1996-12-32", 1, "EPOCH", "no 32nd day"),
    ("oem_false_leap_second", "invalid", "v2_leap_second.oem", ("replace", "2017-01-01T00:00:01 1.0", "2017-01-01T23:59:60 1.0"), "2017-01-01T23:59:60", 1, "EPOCH", "no leap second at the end of 2017-01-01"),
    ("oem_keyword_in_data", "invalid", "v2_overlap.oem", ("after", "2025-03-01T00:05:00", "OBJECT_NAME = PROBE"), "OBJECT_NAME = PROBE", 2, "OBJECT_NAME", "keyword inside ephemeris data"),
    ("oem_useable_before_start", "invalid", "v1_annex.oem", ("replace", "USEABLE_START_TIME = 1996-12-18T12:10:00.331", "USEABLE_START_TIME = 1996-12-18T11:10:00.331"), "USEABLE_START_TIME = 1996-12-18T11", 1, "USEABLE_START_TIME", "useable window outside START..STOP"),
    ("oem_stop_before_start", "invalid", "v2_overlap.oem", ("replace", "STOP_TIME = 2025-03-01T00:20:00", "STOP_TIME = 2025-02-28T00:20:00"), "STOP_TIME = 2025-02-28", 1, "STOP_TIME", "STOP_TIME before START_TIME"),
    ("oem_meta_not_closed", "invalid", "v3_header.oem", ("delete", "META_STOP"), "2023-100T00:00:00.000", 1, "2023-100T00:00:00.000", "a data line inside META (META_STOP missing)"),
    ("oem_data_start_marker", "invalid", "v2_overlap.oem", ("after", "META_STOP", "DATA_START"), "DATA_START", 1, "DATA_START", "OEM data has no DATA_START"),
    ("oem_bad_time_system", "invalid", "v2_overlap.oem", ("replace", "TIME_SYSTEM = UTC", "TIME_SYSTEM = LOCAL"), "TIME_SYSTEM = LOCAL", 1, "TIME_SYSTEM", "not a CCSDS time system"),
    ("oem_unknown_frame", "invalid", "v2_overlap.oem", ("replace", "REF_FRAME = EME2000", "REF_FRAME = ITOKAWA_INERTIAL"), "ITOKAWA_INERTIAL", 1, "REF_FRAME", "not a frame of the ODM"),
    # ---- OEM: covariance
    ("oem_v1_covariance", "invalid", "v1_annex.oem", ("after", "1996-12-30T01:28:02.267", "COVARIANCE_START"), "COVARIANCE_START", 1, "COVARIANCE_START", "covariance is ODM 2.0"),
    ("oem_cov_too_few_columns", "invalid", "v2_accel_cov.oem", ("replace", "4.6189273e-04 6.7824216e-04", "4.6189273e-04"), "4.6189273e-04", 1, "COVARIANCE", "row 2 with 1 value"),
    ("oem_cov_too_many_columns", "invalid", "v2_accel_cov.oem", ("replace", "-3.0700078e-04 -4.2212341e-04 3.2319319e-04", "-3.0700078e-04 -4.2212341e-04 3.2319319e-04 1.0e-04"), "-3.0700078e-04", 1, "COVARIANCE", "row 3 with 4 values"),
    ("oem_cov_bad_number", "invalid", "v2_accel_cov.oem", ("replace", "-2.2118325e-07", "-2.2118325f-07"), "-2.2118325f-07", 1, "CY_DOT_X", "not a number"),
    ("oem_cov_keyword_inside", "invalid", "v2_accel_cov.oem", ("after", "4.6189273e-04 6.7824216e-04", "COV_REF_FRAME = RTN"), "COV_REF_FRAME = RTN", 1, "COV_REF_FRAME", "keyword between matrix rows"),
    ("oem_cov_short_matrix", "invalid", "v2_accel_cov.oem", ("delete", "-3.0302350e-07"), "COVARIANCE_STOP", 1, "COVARIANCE", "5 rows then COVARIANCE_STOP"),
    ("oem_cov_negative_variance", "invalid", "v2_accel_cov.oem", ("replace", "4.6189273e-04 6.7824216e-04", "4.6189273e-04 -6.7824216e-04"), "-6.7824216e-04", 1, "CY_Y", "negative variance"),
    ("oem_cov_correlation", "invalid", "v2_accel_cov.oem", ("replace", "4.6189273e-04 6.7824216e-04", "9.6189273e-04 6.7824216e-04"), "9.6189273e-04", 1, "CY_X", "correlation above 1"),
    ("oem_cov_unknown_frame", "invalid", "v2_accel_cov.oem", ("replace", "COV_REF_FRAME = RTN", "COV_REF_FRAME = RTX"), "RTX", 1, "COV_REF_FRAME", "not a covariance frame"),
    ("oem_cov_not_closed", "invalid", "v2_accel_cov.oem", ("delete", "COVARIANCE_STOP"), None, 0, "COVARIANCE_STOP", "covariance block not closed (last line)"),
    # ---- OEM: standard-valid but refused by this reader
    ("oem_itrf2014", "refused", "v2_overlap.oem", ("replace", "REF_FRAME = EME2000", "REF_FRAME = ITRF2014"), "ITRF2014", 1, "REF_FRAME", "Earth-fixed frame"),
    ("oem_itrf93", "refused", "v1_annex.oem", ("replace", "REF_FRAME = EME2000", "REF_FRAME = ITRF-93"), "ITRF-93", 1, "REF_FRAME", "Earth-fixed frame"),
    ("oem_gtod", "refused", "v2_accel_cov.oem", ("replace", "REF_FRAME = EME2000", "REF_FRAME = GTOD"), "GTOD", 1, "REF_FRAME", "Earth-fixed frame"),
    ("oem_tod", "refused", "v3_header.oem", ("replace", "REF_FRAME = GCRF", "REF_FRAME = TOD"), "REF_FRAME = TOD", 1, "REF_FRAME", "of-date frame"),
    ("oem_ut1", "refused", "v2_overlap.oem", ("replace", "TIME_SYSTEM = UTC", "TIME_SYSTEM = UT1"), "UT1", 1, "TIME_SYSTEM", "UT1 needs Earth-orientation data"),
    ("oem_sclk", "refused", "v2_overlap.oem", ("replace", "TIME_SYSTEM = UTC", "TIME_SYSTEM = SCLK"), "SCLK", 1, "TIME_SYSTEM", "spacecraft clock"),
    # ---- AEM: mandatory and version keywords
    ("aem_v2_attitude_dir", "invalid", "v2_quaternion.aem", ("after", "REF_FRAME_B", "ATTITUDE_DIR = A2B"), "ATTITUDE_DIR = A2B", 1, "ATTITUDE_DIR", "ADM 2.0 has no ATTITUDE_DIR"),
    ("aem_v2_attitude_dir_b2a", "invalid", "v2_overlap.aem", ("after", "REF_FRAME_B", "ATTITUDE_DIR = B2A"), "ATTITUDE_DIR", 1, "ATTITUDE_DIR", "ADM 2.0 has no ATTITUDE_DIR"),
    ("aem_v2_quaternion_type", "invalid", "v2_quaternion.aem", ("after", "ATTITUDE_TYPE", "QUATERNION_TYPE = FIRST"), "QUATERNION_TYPE = FIRST", 1, "QUATERNION_TYPE", "ADM 2.0 has no QUATERNION_TYPE"),
    ("aem_v2_rate_frame", "invalid", "v2_euler_derivative.aem", ("after", "EULER_ROT_SEQ", "RATE_FRAME = REF_FRAME_B"), "RATE_FRAME", 1, "RATE_FRAME", "RATE_FRAME is ADM 1.0"),
    ("aem_v1_angvel_frame", "invalid", "v1_quaternion_rate.aem", ("after", "RATE_FRAME", "ANGVEL_FRAME = SC_BODY_1"), "ANGVEL_FRAME", 1, "ANGVEL_FRAME", "ANGVEL_FRAME is ADM 2.0"),
    ("aem_v1_message_id", "invalid", "v1_euler.aem", ("after", "ORIGINATOR", "MESSAGE_ID = 7"), "MESSAGE_ID", 1, "MESSAGE_ID", "MESSAGE_ID is ADM 2.0"),
    ("aem_v1_missing_attitude_dir", "invalid", "v1_quaternion_annex.aem", ("delete", "ATTITUDE_DIR"), "META_START", 1, "ATTITUDE_DIR", "mandatory in ADM 1.0"),
    ("aem_v1_missing_quaternion_type", "invalid", "v1_quaternion_annex.aem", ("replace", "QUATERNION_TYPE = LAST\nMETA_STOP\n\nDATA_START\n1996-12", "META_STOP\n\nDATA_START\n1996-12"), "META_START", 2, "QUATERNION_TYPE", "mandatory for quaternions in ADM 1.0 (second segment)"),
    ("aem_missing_object_name", "invalid", "v2_quaternion.aem", ("delete", "OBJECT_NAME"), "META_START", 1, "OBJECT_NAME", "mandatory"),
    ("aem_missing_object_id", "invalid", "v1_euler.aem", ("delete", "OBJECT_ID"), "META_START", 1, "OBJECT_ID", "mandatory"),
    ("aem_missing_start_time", "invalid", "v2_overlap.aem", ("delete", "START_TIME = 2023-04-10T00:00:00"), "META_START", 1, "START_TIME", "mandatory"),
    ("aem_missing_stop_time", "invalid", "v1_quaternion_derivative.aem", ("delete", "STOP_TIME = 2006-090T05:00:00.946"), "META_START", 1, "STOP_TIME", "mandatory (USEABLE_STOP_TIME does not replace it)"),
    ("aem_missing_creation_date", "invalid", "v1_quaternion_first_b2a.aem", ("delete", "CREATION_DATE"), "CCSDS_AEM_VERS", 1, "CREATION_DATE", "mandatory header keyword"),
    ("aem_missing_originator", "invalid", "v2_quaternion_angvel.aem", ("delete", "ORIGINATOR"), "CCSDS_AEM_VERS", 1, "ORIGINATOR", "mandatory header keyword"),
    ("aem_unknown_meta_key", "invalid", "v2_quaternion.aem", ("replace", "INTERPOLATION_METHOD", "INTERPOLATION"), "INTERPOLATION = HERMITE", 1, "INTERPOLATION", "INTERPOLATION is the OEM spelling"),
    ("aem_unknown_header_key", "invalid", "v1_euler.aem", ("after", "CREATION_DATE", "CREATOR = ME"), "CREATOR", 1, "CREATOR", "unknown header keyword"),
    ("aem_bad_version", "invalid", "v2_quaternion.aem", ("replace", "CCSDS_AEM_VERS = 2.0", "CCSDS_AEM_VERS = 3.0"), "CCSDS_AEM_VERS", 1, "CCSDS_AEM_VERS", "no ADM AEM version 3"),
    # ---- AEM: types and data
    ("aem_v2_quaternion_rate", "invalid", "v2_quaternion_angvel.aem", ("replace", "QUATERNION/ANGVEL", "QUATERNION/RATE"), "QUATERNION/RATE", 1, "ATTITUDE_TYPE", "QUATERNION/RATE is ADM 1.0"),
    ("aem_v1_quaternion_angvel", "invalid", "v1_quaternion_rate.aem", ("replace", "QUATERNION/RATE", "QUATERNION/ANGVEL"), "QUATERNION/ANGVEL", 1, "ATTITUDE_TYPE", "QUATERNION/ANGVEL is ADM 2.0"),
    ("aem_angvel_without_frame", "invalid", "v2_quaternion_angvel.aem", ("delete", "ANGVEL_FRAME"), "META_START", 1, "ANGVEL_FRAME", "needed by QUATERNION/ANGVEL"),
    ("aem_euler_without_sequence", "invalid", "v1_euler.aem", ("delete", "EULER_ROT_SEQ"), "META_START", 1, "EULER_ROT_SEQ", "needed by EULER_ANGLE"),
    ("aem_euler_bad_sequence", "invalid", "v1_euler.aem", ("replace", "EULER_ROT_SEQ = 312", "EULER_ROT_SEQ = 331"), "EULER_ROT_SEQ", 1, "EULER_ROT_SEQ", "adjacent axes equal"),
    ("aem_unknown_type", "invalid", "v2_quaternion.aem", ("replace", "ATTITUDE_TYPE = QUATERNION", "ATTITUDE_TYPE = QUATERNIONS"), "QUATERNIONS", 1, "ATTITUDE_TYPE", "not an attitude type"),
    ("aem_bad_quaternion_type", "invalid", "v1_quaternion_first_b2a.aem", ("replace", "QUATERNION_TYPE = FIRST", "QUATERNION_TYPE = MIDDLE"), "MIDDLE", 1, "QUATERNION_TYPE", "FIRST or LAST"),
    ("aem_bad_attitude_dir", "invalid", "v1_quaternion_first_b2a.aem", ("replace", "ATTITUDE_DIR = B2A", "ATTITUDE_DIR = A2A"), "A2A", 1, "ATTITUDE_DIR", "A2B or B2A"),
    ("aem_quaternion_norm", "invalid", "v2_quaternion.aem", ("replace", "0.38268 0.92388", "0.38268 0.82388"), "0.82388", 1, "quaternion", "norm 0.90, beyond the 1e-3 tolerance"),
    ("aem_derivative_columns", "invalid", "v1_quaternion_derivative.aem", ("replace", "0.70939 0.70482 0.0 0.0 0.00909 -0.00915", "0.70939 0.70482 0.0 0.0 0.00909"), "0.70939", 1, "DATA", "7 of 8 columns"),
    ("aem_quaternion_extra_column", "invalid", "v1_quaternion_annex.aem", ("replace", "0.42319 -0.45697 0.23784 0.74533", "0.42319 -0.45697 0.23784 0.74533 0.0"), "0.42319", 1, "DATA", "5 columns for QUATERNION"),
    ("aem_bad_number", "invalid", "v1_euler.aem", ("replace", "36.45409", "36.45.409"), "36.45.409", 1, "ANGLE_1", "not a number"),
    ("aem_keyword_in_data", "invalid", "v1_quaternion_annex.aem", ("after", "1996-11-28T22:08:03.5555", "ATTITUDE_TYPE = QUATERNION"), "ATTITUDE_TYPE = QUATERNION", 2, "ATTITUDE_TYPE", "keyword inside attitude data"),
    ("aem_data_stop_missing", "invalid", "v2_quaternion_angvel.aem", ("delete", "DATA_STOP"), None, 0, "DATA_STOP", "DATA block not closed (last line)"),
    ("aem_duplicate_epoch", "invalid", "v2_euler_derivative.aem", ("replace", "2023-04-10T00:02:00 90.0", "2023-04-10T00:01:00 90.0"), "2023-04-10T00:01:00 90.0", 1, "EPOCH", "duplicate epoch in a segment"),
    ("aem_two_body_frames", "invalid", "v2_quaternion.aem", ("replace", "REF_FRAME_A = EME2000", "REF_FRAME_A = SC_BODY_1"), "REF_FRAME_B", 1, "REF_FRAME_B", "two spacecraft body frames"),
    ("aem_no_body_frame", "invalid", "v1_euler.aem", ("replace", "REF_FRAME_B = SC_BODY_1", "REF_FRAME_B = ICRF"), "REF_FRAME_B", 1, "REF_FRAME_B", "no spacecraft body frame"),
    ("aem_sc_camera_frame", "invalid", "v2_euler_derivative.aem", ("replace", "INSTRUMENT_CAMERA", "SC_CAMERA"), "SC_CAMERA", 1, "REF_FRAME_B", "SC_CAMERA is not an ADM frame"),
    ("aem_fixed_in_body_slot", "invalid", "v2_quaternion.aem", ("replace", "REF_FRAME_B = STARTRACKER_1", "REF_FRAME_B = ITOKAWA_FIXED"), "ITOKAWA_FIXED", 1, "REF_FRAME_B", "a body-fixed celestial frame is not a spacecraft frame (refused as rotating)"),
    ("aem_useable_after_stop", "invalid", "v2_quaternion.aem", ("replace", "USEABLE_STOP_TIME = 2023-04-10T00:02:00", "USEABLE_STOP_TIME = 2023-04-10T00:03:00"), "USEABLE_STOP_TIME", 1, "USEABLE_STOP_TIME", "useable window outside START..STOP"),
    ("aem_spin_columns", "invalid", "v2_spin.aem", ("replace", "2025-03-01T00:15:00 ", "2025-03-01T00:15:00 1.0 "), "2025-03-01T00:15:00", 1, "DATA", "SPIN has 4 data columns"),
    ("aem_spin_nutation_columns", "invalid", "v2_spin_nutation.aem", ("replace", " 7200.0 ", " "), "2025-03-01T00:00:00 ", 1, "DATA", "SPIN/NUTATION has 7 data columns"),
    ("aem_spin_bad_rate", "invalid", "v2_spin.aem", ("replace", "2025-03-01T00:30:00 ", "2025-03-01T00:30:00 x"), "2025-03-01T00:30:00 x", 1, "SPIN_ALPHA", "not a number"),
    ("aem_spin_zero_period", "invalid", "v1_spin_nutation.aem", ("replace", " 7200.0 ", " 0.0 "), "2025-03-01T00:00:00 ", 1, "NUTATION_PER", "a nutation period of zero"),
    ("aem_v1_spin_nutation_mom", "invalid", "v1_spin_nutation.aem", ("replace", "ATTITUDE_TYPE = SPIN/NUTATION", "ATTITUDE_TYPE = SPIN/NUTATION_MOM"), "ATTITUDE_TYPE", 1, "ATTITUDE_TYPE", "SPIN/NUTATION_MOM is an ADM 2.0 type"),
    ("oem_conflicting_duplicate", "invalid", "v2_duplicate_records.oem", ("replace", "2025-03-01T00:15:00.000 1.00 0.1200", "2025-03-01T00:15:00.000 1.00 0.1201"), "0.1201", 1, "EPOCH", "same epoch, other values"),
    # ---- NDM/XML
    ("xml_not_closed", "invalid", "oem_v1_annex.xml", ("delete", "      </metadata>"), "</segment>", 1, "XML", "an element not closed"),
    ("xml_bad_number", "invalid", "oem_v1_annex.xml", ("replace", "<X>2789.619</X>", "<X>2789.6.19</X>"), "2789.6.19", 1, "X", "not a number"),
    ("xml_kvn_unit", "invalid", "oem_v1_annex.xml", ("replace", "<X>2789.619</X>", "<X>2789.619 [km]</X>"), "[km]", 1, "X", "units in brackets are KVN-only"),
    ("xml_kvn_marker", "invalid", "aem_v2_quaternion.xml", ("after", "  <body>", "META_START"), "META_START", 1, "META_START", "a KVN marker inside NDM/XML"),
    ("xml_missing_element", "invalid", "oem_v1_annex.xml", ("delete", "          <Z_DOT>-1.04195</Z_DOT>"), "<stateVector>", 1, "Z_DOT", "a state vector without Z_DOT"),
    ("xml_missing_object_id", "invalid", "aem_v1_euler.xml", ("delete", "        <OBJECT_ID>"), "<metadata>", 1, "OBJECT_ID", "mandatory metadata element missing"),
    ("xml_unknown_keyword", "invalid", "oem_v2_accel_cov.xml", ("after", "        <STOP_TIME>", "        <INTERPOLATIONS>HERMITE</INTERPOLATIONS>"), "INTERPOLATIONS", 1, "INTERPOLATIONS", "unknown metadata element"),
    ("xml_unexpected_element", "invalid", "aem_v2_quaternion.xml", ("replace", "<quaternionState>", "<quaternionState><EXTRA>1</EXTRA>"), "<EXTRA>", 1, "EXTRA", "an element the schema does not have (numbers are read in order)"),
    ("xml_wrong_root", "invalid", "oem_v1_annex.xml", ("replace_all", "oem", "opm"), "<opm", 1, "opm", "an OPM is not an OEM"),
    ("xml_wrong_id", "invalid", "aem_v1_euler.xml", ("replace", 'id="CCSDS_AEM_VERS"', 'id="CCSDS_OEM_VERS"'), "<aem", 1, "id", "the id attribute names the message"),
    ("xml_unsorted", "invalid", "aem_v2_spin_nutation.xml", ("replace", "<EPOCH>2025-03-01T00:30:00</EPOCH>", "<EPOCH>2025-03-01T00:10:00</EPOCH>"), "2025-03-01T00:10:00", 1, "EPOCH", "epochs must increase (the KVN rules apply, at the XML line)"),
    # ---- AEM: standard-valid but refused by this reader
    ("aem_spin_b2a", "refused", "v1_spin.aem", ("replace", "ATTITUDE_DIR = A2B\nTIME", "ATTITUDE_DIR = B2A\nTIME"), "ATTITUDE_TYPE", 1, "ATTITUDE_TYPE", "a spin axis is given in the reference frame: B2A would be a guess"),
    ("aem_itrf_reference", "refused", "v1_quaternion_annex.aem", ("replace", "REF_FRAME_A = EME2000", "REF_FRAME_A = ITRF2014"), "ITRF2014", 1, "REF_FRAME_A", "Earth-fixed reference frame"),
    ("aem_tod_reference", "refused", "v2_overlap.aem", ("replace", "REF_FRAME_A = EME2000", "REF_FRAME_A = TOD"), "REF_FRAME_A = TOD", 1, "REF_FRAME_A", "of-date reference frame"),
    ("aem_lvlh_reference", "refused", "v1_euler_rate.aem", ("replace", "REF_FRAME_B = ICRF", "REF_FRAME_B = LVLH"), "LVLH", 1, "REF_FRAME_B", "orbit-relative reference frame"),
    ("xml_spin_b2a", "refused", "aem_annex_g2_spin.xml", ("replace", "<ATTITUDE_DIR>A2B</ATTITUDE_DIR>", "<ATTITUDE_DIR>B2A</ATTITUDE_DIR>"), "<ATTITUDE_TYPE>", 1, "ATTITUDE_TYPE", "a spin state from the body to the reference frame"),
    ("aem_met", "refused", "v2_quaternion.aem", ("replace", "TIME_SYSTEM = UTC", "TIME_SYSTEM = MET"), "TIME_SYSTEM = MET", 1, "TIME_SYSTEM", "mission elapsed time without its epoch"),
]


def edit(text, op):
    if op[0] == "replace_all":
        assert op[1] in text, op
        return text.replace(op[1], op[2])
    if op[0] == "replace":
        assert op[1] in text, op
        return text.replace(op[1], op[2], 1)
    lines = text.split("\n")
    idx = next(i for i, l in enumerate(lines) if l.startswith(op[1]))
    if op[0] == "delete":
        del lines[idx]
    else:
        lines.insert(idx + 1, op[2])
    return "\n".join(lines)


def main():
    out = ["# Conformance cases: written by make_cases.py (valid files by hand, from the ODM/ADM annex examples).",
           "# verdict: accept | invalid (the standard forbids it) | refused (valid, but this reader cannot use it);",
           "# line and field: where the rejection must point.", ""]
    for kind, files in VALID.items():
        for f in files:
            out += ["[[case]]", f'file = "{kind}/{f}"', 'verdict = "accept"', ""]
    for sub in ["invalid", "refused"]:
        os.makedirs(sub, exist_ok=True)
    for name, verdict, base, op, at, nth, field, why in CASES:
        kind = base.split(".")[-1]
        text = open(f"{kind}/{base}").read()
        new = edit(text, op)
        assert new != text, name
        lines = new.split("\n")
        if at is None:
            line = len(new.rstrip("\n").split("\n"))
        else:
            hits = [i + 1 for i, l in enumerate(lines) if at in l]
            line = hits[nth - 1]
        path = f"{verdict}/{name}.{kind}"
        with open(path, "w") as fh:
            fh.write(new)
        out += ["[[case]]", f'file = "{path}"', f'verdict = "{verdict}"', f"line = {line}",
                f'field = "{field}"', f'why = "{why}"', ""]
    with open("cases.toml", "w") as fh:
        fh.write("\n".join(out))


main()
