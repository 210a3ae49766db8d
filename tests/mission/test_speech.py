import wave

import pytest

from seeknav.mission.speech import EspeakSpeaker, Speaker, TextSpeaker, espeak_available, make_speaker


def test_text_speaker_logs_lines_with_times():
    lines = []
    s = TextSpeaker(echo=lines.append)
    s.say("Building map.", stamp=1.5)
    s.say("Object found, moving forward.", stamp=2.25)
    assert isinstance(s, Speaker)
    assert [u.text for u in s.log] == ["Building map.", "Object found, moving forward."]
    assert [u.stamp for u in s.log] == [1.5, 2.25]
    assert s.log[0].as_dict() == {"t": 1.5, "text": "Building map."}
    assert lines[1].endswith("Object found, moving forward.")


@pytest.mark.skipif(not espeak_available(), reason="espeak-ng is not installed")
def test_espeak_writes_valid_wav_files(tmp_path):
    s = EspeakSpeaker(tmp_path / "speech")
    u = s.say("Experiment ends, thanks.", stamp=3.0)
    assert u.wav is not None
    with wave.open(u.wav) as w:
        assert w.getnchannels() == 1 and w.getframerate() > 8000
        seconds = w.getnframes() / w.getframerate()
    assert 0.5 < seconds < 5.0  # a short sentence, not silence
    assert not [p for p in (tmp_path / "speech").iterdir() if p.name.startswith(".")]
    assert isinstance(make_speaker(tmp_path / "x"), EspeakSpeaker)


def test_make_speaker_without_folder_is_text_only():
    assert type(make_speaker(None)) is TextSpeaker
