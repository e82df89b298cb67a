"""Checks of trace files shared by the rig tests: every channel opens as Foxglove would open it."""
import json

import jsonschema
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap_protobuf.decoder import DecoderFactory

WELL_KNOWN = {v for k, v in vars(MessageEncoding).items() if not k.startswith("_")}
SCHEMA_KNOWN = {v for k, v in vars(SchemaEncoding).items() if not k.startswith("_")}


class JsonDecoderFactory(McapDecoderFactory):
    """JSON messages decoded as JSON (mcap ships no decoder for them)."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == MessageEncoding.JSON else None



def check_all_channels(path) -> dict:
    """Open a trace with the plain mcap reader: every channel in a well-known encoding with a schema
    in a well-known encoding; every protobuf message decoded by mcap_protobuf from the file's
    FileDescriptorSet, every JSON message valid against its channel's jsonschema. Returns
    {topic: [decoded message]}."""
    out: dict = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonDecoderFactory()])
        summary = reader.get_summary()
        for channel in summary.channels.values():
            assert channel.message_encoding in WELL_KNOWN, (channel.topic, channel.message_encoding)
            assert channel.schema_id != 0, f"{channel.topic} has no schema"
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding in SCHEMA_KNOWN, (channel.topic, schema.encoding)
            out[channel.topic] = []
        validators = {sid: jsonschema.Draft202012Validator(json.loads(s.data))
                      for sid, s in summary.schemas.items() if s.encoding == "jsonschema"}
        for v in validators.values():
            v.check_schema(v.schema)
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.message_encoding == "json":
                validators[schema.id].validate(decoded)
            else:
                assert type(decoded).DESCRIPTOR.full_name == schema.name
            out[channel.topic].append((message, decoded))
    return out
