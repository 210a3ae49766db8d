"""SCIP 2.0 encoding, framing and check characters against byte strings of the specification.

Spec = Hokuyo, "URG Series Communication Protocol Specification, SCIP 2.0"; the section named
in each comment is where the bytes come from. Byte strings marked "constructed" are built by
hand here (their check characters worked out by hand in the comment) to exercise the framing.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from seeknav.drivers import scip
from seeknav.drivers.errors import ChecksumError, MalformedResponse

# Spec, "Data encoding and decoding": the 2- and 3-character encoding examples.
SPEC_2CHAR = (1234, b"CB")
SPEC_3CHAR = (5432, b"1Dh")

# Spec, "PP" (sensor parameters), URG-04LX example answer.
SPEC_PP = (
    b"PP\n00P\n"
    b"MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.);N\n"
    b"DMIN:20;4\n"
    b"DMAX:5600;_\n"
    b"ARES:1024;\\\n"
    b"AMIN:44;7\n"
    b"AMAX:725;o\n"
    b"AFRT:384;6\n"
    b"SCAN:600;e\n"
    b"\n"
)

# Spec, "VV" (version information), the URG-04LX lines whose text does not vary by unit.
SPEC_VV_LINES = (
    b"VEND:Hokuyo Automatic Co.,Ltd.;[",
    b"PROD:SOKUIKI Sensor URG-04LX;[",
    b"PROT:SCIP 2.0;N",
)


def test_spec_encoding_examples_both_ways():
    value, chars = SPEC_2CHAR
    assert scip.encode_value(value, 2) == chars and scip.decode_value(chars) == value
    value, chars = SPEC_3CHAR
    assert scip.encode_value(value, 3) == chars and scip.decode_value(chars) == value


def test_encoding_is_six_bits_per_character_plus_0x30():
    assert scip.encode_value(0, 3) == b"000"
    assert scip.encode_value(63, 2) == b"0o"  # 0x30 + 63 = 0x6F
    assert scip.encode_value(4095, 2) == b"oo"
    with pytest.raises(ValueError):
        scip.encode_value(4096, 2)
    with pytest.raises(ValueError):
        scip.encode_value(-1, 3)
    with pytest.raises(MalformedResponse):
        scip.decode_values(b"0/0", 3)  # '/' is below 0x30
    with pytest.raises(MalformedResponse):
        scip.decode_values(b"0000", 3)  # not whole values


@given(st.lists(st.integers(0, (1 << 18) - 1), max_size=50), st.sampled_from([3, 4]))
def test_values_round_trip(values, width):
    decoded = scip.decode_values(scip.encode_values(values, width), width)
    assert decoded.dtype == np.int64 and decoded.tolist() == values


def test_status_check_characters_from_the_spec():
    # Spec, "Communication format": "00" -> 'P' (MD/GD success), "99" -> 'b' (MD data).
    assert chr(scip.checksum(b"00")) == "P"
    assert chr(scip.checksum(b"99")) == "b"
    assert scip.parse_response(b"BM\n00P\n").status == "00"
    assert scip.parse_response(b"MD0044072501000\n99b\n00?Xg\n").status == "99"


def test_pp_example_parses_with_every_check_character():
    buf = scip.FrameBuffer()
    buf.feed(SPEC_PP)
    response = scip.parse_response(buf.next_frame())
    items = scip.parse_info(response)
    assert response.command == "PP" and response.status == "00"
    assert items == {
        "MODL": "URG-04LX(Hokuyo Automatic Co.,Ltd.)", "DMIN": "20", "DMAX": "5600", "ARES": "1024",
        "AMIN": "44", "AMAX": "725", "AFRT": "384", "SCAN": "600",
    }
    # and the encoder writes the very same bytes
    assert scip.encode_response(b"PP", "00", scip.info_lines(items), info=True) == SPEC_PP


def test_vv_lines_check_without_the_semicolon():
    frame = b"VV\n00P\n" + b"\n".join(SPEC_VV_LINES) + b"\n"
    items = scip.parse_info(scip.parse_response(frame))
    assert items["PROT"] == "SCIP 2.0" and items["VEND"] == "Hokuyo Automatic Co.,Ltd."
    damaged = frame.replace(b"SCIP 2.0;N", b"SCIP 2.1;N")
    with pytest.raises(ChecksumError):
        scip.parse_response(damaged)


def test_commands_encode_as_the_spec_writes_them():
    # Spec, "GD"/"MD" command formats: start (4), end (4), cluster (2) [, interval (1), count (2)].
    assert scip.distance_command(start=44, end=725).encode() == b"GD0044072501\n"
    assert scip.distance_command(start=44, end=725, encoding=2).encode() == b"GS0044072501\n"
    assert scip.multi_distance_command(start=44, end=725, count=0).encode() == b"MD0044072501000\n"
    assert scip.multi_distance_command(start=0, end=768, cluster=3, interval=1, count=5, encoding=2,
                                       tag="t1").encode() == b"MS0000076803105;t1\n"
    assert [c().encode() for c in (scip.version_command, scip.parameters_command, scip.status_command,
                                   scip.laser_on_command, scip.laser_off_command, scip.reset_command,
                                   scip.scip2_command)] == [b"VV\n", b"PP\n", b"II\n", b"BM\n", b"QT\n",
                                                            b"RS\n", b"SCIP2.0\n"]
    with pytest.raises(ValueError):
        scip.distance_command(start=100, end=50)
    with pytest.raises(ValueError):
        scip.laser_on_command(tag="has;semicolon")


def test_md_echo_counts_the_remaining_scans():
    cmd = scip.multi_distance_command(start=44, end=725, count=3)
    assert [scip.multi_echo(cmd, k) for k in (2, 1, 0)] == [
        b"MD0044072501002", b"MD0044072501001", b"MD0044072501000"]
    pattern = scip.echo_pattern(cmd)
    assert pattern.match(b"MD0044072501001\n") and not pattern.match(b"MD0044072502001\n")


# constructed: GD of steps 44..46 -> readings 1234 ("0CB"), 5432 ("1Dh"), 20 ("00D"); time-stamp
# 1000 ms = "00?X". Sums: "00?X" = 247, 247 & 63 = 55, + 48 = 'g'; "0CB1Dh00D" = 566 -> 54 -> 'f'.
GD_FRAME = b"GD0044004601\n00P\n00?Xg\n0CB1Dh00Df\n\n"


def test_distance_response_decodes_time_stamp_and_readings():
    response = scip.parse_response(GD_FRAME[:-1])
    data = scip.decode_distance(response, encoding=3, expected=3)
    assert data.timestamp_ms == 1000 and data.values.tolist() == [1234, 5432, 20]
    assert scip.encode_distance(b"GD0044004601", "00", 1000, [1234, 5432, 20], encoding=3) == GD_FRAME
    with pytest.raises(MalformedResponse):
        scip.decode_distance(response, encoding=3, expected=4)


def test_a_scan_splits_into_64_byte_lines_and_values_may_straddle_them():
    values = np.arange(682) * 7 + 20
    frame = scip.encode_distance(b"MD0044072501000", "99", 123456, values, encoding=3)
    lines = frame.split(b"\n")
    assert lines[-2:] == [b"", b""]  # the empty line ends the response
    data_lines = lines[3:-2]
    assert [len(x) for x in data_lines] == [65] * 31 + [63]  # 682 * 3 = 2046 = 31 * 64 + 62
    response = scip.parse_response(frame)
    data = scip.decode_distance(response, encoding=3, expected=682)
    assert data.values.tolist() == values.tolist() and data.timestamp_ms == 123456 and data.remaining == 0


def test_a_wrong_check_character_is_a_checksum_error():
    bad = GD_FRAME.replace(b"00Df", b"00Dg")
    with pytest.raises(ChecksumError):
        scip.parse_response(bad)
    with pytest.raises(ChecksumError):
        scip.parse_response(b"BM\n00Q\n")
    with pytest.raises(MalformedResponse):
        scip.parse_response(b"BM\n")


def test_frame_buffer_cuts_at_empty_lines_whatever_the_chunks():
    stream = b"\n" + GD_FRAME + b"BM\n02R\n\n" + b"QT\n00"
    buf = scip.FrameBuffer()
    frames = []
    for i in range(len(stream)):  # one byte at a time
        buf.feed(stream[i : i + 1])
        while (f := buf.next_frame()) is not None:
            frames.append(f)
    assert frames == [GD_FRAME[:-1], b"BM\n02R\n"]
    assert buf.pending() == 5


def test_find_response_skips_garbage_before_the_echo():
    cmd = scip.distance_command(start=44, end=46)
    response, skipped = scip.find_response(b"\x07x\nzz" + GD_FRAME[:-1], cmd)
    assert skipped == 5 and response is not None and response.status == "00"
    assert scip.find_response(b"noise\n", cmd) == (None, 6)


def test_status_meanings():
    assert scip.status_meaning("GD", "10") == "the laser is off"
    assert scip.status_meaning("BM", "02") == "the laser is already switched on"
    assert scip.status_meaning("MD", "04") == "the end step is out of range"
    assert "undefined command" in scip.status_meaning("XX", "0E")
    assert scip.status_meaning("MD", "60").startswith("hardware trouble")
    assert scip.is_ok("MD", "99") and scip.is_ok("BM", "02") and not scip.is_ok("GD", "10")


def test_scip11_answer_to_the_mode_switch_has_no_check_character():
    assert scip.parse_response(b"SCIP2.0\n0\n") == scip.Response(b"SCIP2.0", "0")
    # Spec: in SCIP 2.0 mode the switch is an unknown command, "0E" with check character 'e'.
    assert scip.parse_response(b"SCIP2.0\n0Ee\n").status == "0E"


def test_time_stamp_unwraps_across_24_bits():
    u = scip.TimestampUnwrapper()
    got = [u.update(t) for t in (scip.TIMESTAMP_MODULUS - 100, scip.TIMESTAMP_MODULUS - 1, 0, 99)]
    assert np.all(np.diff(got) > 0) and got[-1] - got[0] == 199


def test_command_lines_accept_cr_lf_and_crlf_and_tags():
    lines, rest = scip.parse_command_lines(b"BM\rQT\r\nMD0044072501000;abc\nGD00")
    assert lines == [b"BM", b"QT", b"MD0044072501000;abc"] and rest == b"GD00"
    cmd = scip.Command.parse(lines[2])
    assert (cmd.name, cmd.params, cmd.tag) == ("MD", "0044072501000", "abc")
    assert cmd.echo == lines[2]


# Lines a real URG-04LX (firmware 3.2.00) answers to VV and II, with the device's own check
# characters, as quoted in public emulator sources that reproduce the device (their comments
# show a space after some colons and commas that the device does not send; without it every
# check character agrees).
REAL_DEVICE_LINES = [
    ("VEND:Hokuyo Automatic Co.,Ltd.", "["),
    ("PROD:SOKUIKI Sensor URG-04LX", "["),
    ("FIRM:3.2.00(28/Aug./2007)", "f"),
    ("PROT:SCIP 2.0", "N"),
    ("SERI:H0508486", "T"),
    ("MODL:URG-04LX(Hokuyo Automatic Co.,Ltd.)", "N"),
    ("LASR:OFF", "7"),
    ("SCSP:Initial(600[rpm])<-Default setting by user", "A"),
    ("MESM:Measuring by Sensitive Mode", "A"),
    ("SBPS:19200[bps]<-Default setting by user", "A"),
    ("STAT:Sensor works well.", "8"),
]


@pytest.mark.parametrize("text, check", REAL_DEVICE_LINES)
def test_check_characters_of_a_real_device(text, check):
    from seeknav.drivers.scip import checksum

    assert checksum(text.encode("ascii")) == ord(check)
