"""The models folder on the real tiny GGUF: manifest fields read from its metadata, the folder's rules, and a
variant made by llama.cpp's quantizer that loads and answers under the grammar."""
from __future__ import annotations

import hashlib
import json

import pytest

from runtime.config import MissingInputError
from runtime.llm import tiny_model_path
from runtime.models import (add_model, bundled_model, ensure_manifest, get_model, list_models, models_dir,
                            quantize_model, read_gguf_metadata, unregistered)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A models folder holding the tiny model (linked) with its manifest."""
    d = tmp_path_factory.mktemp("models")
    add_model(tiny_model_path(), d, mode="symlink")
    return d


def test_manifest_fields_come_from_the_gguf(folder):
    tiny = tiny_model_path()
    (m,) = list_models(folder)
    assert m.name == "SmolLM2-135M-Instruct.Q4_1" and m.file == tiny.name
    assert m.quantization == "Q4_1" and m.file_type == 3 and m.quantized
    assert m.parameter_count == 134_515_008          # the tensors' elements (general.size_label says 135M)
    assert m.context_length == 8192 and m.chat_template and m.architecture == "llama"
    assert m.size_bytes == tiny.stat().st_size
    assert m.sha256 == hashlib.sha256(tiny.read_bytes()).hexdigest()
    assert m.tensor_types["Q4_1"] > 200 and sum(m.tensor_types.values()) == 272
    assert m.source == {"kind": "added", "from": str(tiny), "how": "symlink"}
    on_disk = json.loads((folder / f"{m.name}.json").read_text())
    assert on_disk["sha256"] == m.sha256 and on_disk["parameter_count"] == m.parameter_count


def test_folder_setting_and_errors(tmp_path, monkeypatch):
    monkeypatch.setenv("NUTRI_ATLAS_MODELS", str(tmp_path / "from_env"))
    assert models_dir() == (tmp_path / "from_env").resolve() and models_dir().is_dir()
    assert models_dir(tmp_path / "flag") == (tmp_path / "flag").resolve()
    monkeypatch.delenv("NUTRI_ATLAS_MODELS")
    from runtime.config import HomeLayout

    assert models_dir() == HomeLayout.default().root / "models"
    bad = tmp_path / "not.gguf"
    bad.write_bytes(b"GGML but not really" * 10)
    with pytest.raises(ValueError, match="not a readable GGUF"):
        read_gguf_metadata(bad)
    with pytest.raises(MissingInputError, match="No model 'nope'"):
        get_model("nope", tmp_path / "flag")
    with pytest.raises(MissingInputError, match="No bundled model"):
        bundled_model("nope")
    assert bundled_model("smollm2-135m") == tiny_model_path()


def test_a_file_dropped_into_the_folder_is_registered_in_place(tmp_path):
    d = tmp_path / "models"
    d.mkdir()
    (d / "My Model.gguf").symlink_to(tiny_model_path())
    assert [p.name for p in unregistered(d)] == ["My Model.gguf"]
    m = ensure_manifest("My-Model", d)
    assert m.file == "My-Model.gguf" and (d / "My-Model.gguf").exists() and not (d / "My Model.gguf").exists()
    assert unregistered(d) == [] and [x.name for x in list_models(d)] == ["My-Model"]
    with pytest.raises(FileExistsError):
        add_model(tiny_model_path(), d, mode="symlink", name="My-Model")


def test_quantize_makes_a_loadable_variant_of_the_right_type(folder):
    results = quantize_model("SmolLM2-135M-Instruct.Q4_1", ["Q8_0", "IQ2_XS", "NOPE"], folder, nthread=2)
    q8, iq2, nope = results
    assert iq2.manifest is None and "importance matrix" in iq2.error
    assert nope.manifest is None and "no type NOPE" in nope.error
    m = q8.manifest
    assert m is not None and q8.error is None
    assert m.name == "SmolLM2-135M-Instruct.Q8_0.from-Q4_1" and m.quantization == "Q8_0"
    assert set(m.tensor_types) == {"F32", "Q8_0"}            # every weight matrix re-quantized to Q8_0
    assert m.parameter_count == 134_515_008 and m.chat_template
    src = m.source
    assert src["kind"] == "quantized" and src["base"] == "SmolLM2-135M-Instruct.Q4_1"
    assert src["allow_requantize"] is True and src["requantized"] is True and src["base_quantization"] == "Q4_1"
    assert src["fallback_tensors"] == 0 and src["variant_bpw"] > src["base_bpw"]
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]      # no temporary file left
    # refused without allow_requantize: llama.cpp will not quantize quantized tensors
    (refused,) = quantize_model("SmolLM2-135M-Instruct.Q4_1", ["Q4_0"], folder, allow_requantize=False, nthread=2)
    assert refused.manifest is None and "returned" in refused.error
    # the variant loads and answers under the schema's grammar
    from runtime.estimators import ANSWER_SCHEMA, SYSTEM_PROMPT, parse_answer
    from runtime.llm import LlamaCppClient

    client = LlamaCppClient(m.path(folder), n_ctx=512)
    call = client.chat([{"role": "system", "content": SYSTEM_PROMPT},
                        {"role": "user", "content": "Meal: 120 g of bananas."}], schema=ANSWER_SCHEMA, max_tokens=64)
    assert call.ok and parse_answer(call.text) is not None


def test_models_command_lists_json(folder, capsys):
    from runtime.cli import main

    assert main(["models", "list", "--dir", str(folder), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "SmolLM2-135M-Instruct.Q4_1" in [m["name"] for m in out["models"]] and out["unregistered"] == []
