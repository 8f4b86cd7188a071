//! The JSON schemas (`jsonschema` encoding) of the Foxglove messages written to the MCAP file:
//! `foxglove.PointCloud`, `foxglove.SceneUpdate`, `foxglove.PosesInFrame` and
//! `foxglove.FrameTransforms`, with the field names and types of Foxglove's published schemas.
//!
//! Foxglove recognises a well-known message by its schema name; the schema text tells any other
//! reader the fields. Bytes fields are base64 strings (`contentEncoding: base64`), as Foxglove's
//! JSON encoding has them.

use serde_json::{Value, json};

/// `foxglove.PointCloud`.
pub const POINT_CLOUD: &str = "foxglove.PointCloud";
/// `foxglove.SceneUpdate`.
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";
/// `foxglove.PosesInFrame`.
pub const POSES_IN_FRAME: &str = "foxglove.PosesInFrame";
/// `foxglove.FrameTransforms`.
pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";

/// The schema text of a message type named above, compact JSON; `None` for another name.
pub fn schema_text(name: &str) -> Option<String> {
    let schema = match name {
        POINT_CLOUD => point_cloud(),
        SCENE_UPDATE => scene_update(),
        POSES_IN_FRAME => poses_in_frame(),
        FRAME_TRANSFORMS => frame_transforms(),
        _ => return None,
    };
    Some(schema.to_string())
}

/// An object type with these properties, all required unless listed in `optional`.
fn object(title: &str, properties: Value, optional: &[&str]) -> Value {
    let required: Vec<&str> = properties
        .as_object()
        .map(|p| {
            p.keys()
                .map(String::as_str)
                .filter(|k| !optional.contains(k))
                .collect()
        })
        .unwrap_or_default();
    json!({"title": title, "type": "object", "properties": properties, "required": required})
}

fn number() -> Value {
    json!({"type": "number"})
}

fn uint() -> Value {
    json!({"type": "integer", "minimum": 0})
}

fn string() -> Value {
    json!({"type": "string"})
}

fn boolean() -> Value {
    json!({"type": "boolean"})
}

fn bytes() -> Value {
    json!({"type": "string", "contentEncoding": "base64"})
}

fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}

fn time() -> Value {
    json!({"type": "object", "title": "time", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
    }})
}

fn duration() -> Value {
    json!({"type": "object", "title": "duration", "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
    }})
}

fn xyz(title: &str) -> Value {
    object(
        title,
        json!({"x": number(), "y": number(), "z": number()}),
        &[],
    )
}

fn vector3() -> Value {
    xyz("foxglove.Vector3")
}

fn point3() -> Value {
    xyz("foxglove.Point3")
}

fn quaternion() -> Value {
    object(
        "foxglove.Quaternion",
        json!({"x": number(), "y": number(), "z": number(), "w": number()}),
        &[],
    )
}

fn pose() -> Value {
    object(
        "foxglove.Pose",
        json!({"position": vector3(), "orientation": quaternion()}),
        &[],
    )
}

fn color() -> Value {
    object(
        "foxglove.Color",
        json!({"r": number(), "g": number(), "b": number(), "a": number()}),
        &[],
    )
}

/// An enumeration: integer constants with their names.
fn numbered(title: &str, names: &[&str]) -> Value {
    let cases: Vec<Value> = names
        .iter()
        .enumerate()
        .map(|(i, n)| json!({"title": n, "const": i}))
        .collect();
    json!({"title": title, "oneOf": cases})
}

fn point_cloud() -> Value {
    let field = object(
        "foxglove.PackedElementField",
        json!({
            "name": string(),
            "offset": uint(),
            "type": numbered("foxglove.NumericType", &[
                "UNKNOWN", "UINT8", "INT8", "UINT16", "INT16", "UINT32", "INT32", "FLOAT32",
                "FLOAT64",
            ]),
        }),
        &[],
    );
    object(
        POINT_CLOUD,
        json!({
            "timestamp": time(),
            "frame_id": string(),
            "pose": pose(),
            "point_stride": uint(),
            "fields": array(field),
            "data": bytes(),
        }),
        &[],
    )
}

fn scene_update() -> Value {
    let arrow = object(
        "foxglove.ArrowPrimitive",
        json!({"pose": pose(), "shaft_length": number(), "shaft_diameter": number(),
               "head_length": number(), "head_diameter": number(), "color": color()}),
        &[],
    );
    let cube = object(
        "foxglove.CubePrimitive",
        json!({"pose": pose(), "size": vector3(), "color": color()}),
        &[],
    );
    let sphere = object(
        "foxglove.SpherePrimitive",
        json!({"pose": pose(), "size": vector3(), "color": color()}),
        &[],
    );
    let cylinder = object(
        "foxglove.CylinderPrimitive",
        json!({"pose": pose(), "size": vector3(), "bottom_scale": number(),
               "top_scale": number(), "color": color()}),
        &[],
    );
    let line = object(
        "foxglove.LinePrimitive",
        json!({
            "type": numbered("foxglove.LineType", &["LINE_STRIP", "LINE_LOOP", "LINE_LIST"]),
            "pose": pose(), "thickness": number(), "scale_invariant": boolean(),
            "points": array(point3()), "color": color(), "colors": array(color()),
            "indices": array(uint()),
        }),
        &[],
    );
    let triangles = object(
        "foxglove.TriangleListPrimitive",
        json!({"pose": pose(), "points": array(point3()), "color": color(),
               "colors": array(color()), "indices": array(uint())}),
        &[],
    );
    let text = object(
        "foxglove.TextPrimitive",
        json!({"pose": pose(), "billboard": boolean(), "font_size": number(),
               "scale_invariant": boolean(), "color": color(), "text": string()}),
        &[],
    );
    let model = object(
        "foxglove.ModelPrimitive",
        json!({"pose": pose(), "scale": vector3(), "color": color(),
               "override_color": boolean(), "url": string(), "media_type": string(),
               "data": bytes()}),
        &[],
    );
    let key_value = object(
        "foxglove.KeyValuePair",
        json!({"key": string(), "value": string()}),
        &[],
    );
    let entity = object(
        "foxglove.SceneEntity",
        json!({
            "timestamp": time(), "frame_id": string(), "id": string(), "lifetime": duration(),
            "frame_locked": boolean(), "metadata": array(key_value), "arrows": array(arrow),
            "cubes": array(cube), "spheres": array(sphere), "cylinders": array(cylinder),
            "lines": array(line), "triangles": array(triangles), "texts": array(text),
            "models": array(model),
        }),
        &[],
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        json!({
            "timestamp": time(),
            "type": numbered("foxglove.SceneEntityDeletionType", &["MATCHING_ID", "ALL"]),
            "id": string(),
        }),
        &[],
    );
    object(
        SCENE_UPDATE,
        json!({"deletions": array(deletion), "entities": array(entity)}),
        &[],
    )
}

fn poses_in_frame() -> Value {
    object(
        POSES_IN_FRAME,
        json!({"timestamp": time(), "frame_id": string(), "poses": array(pose())}),
        &[],
    )
}

fn frame_transforms() -> Value {
    let transform = object(
        "foxglove.FrameTransform",
        json!({"timestamp": time(), "parent_frame_id": string(), "child_frame_id": string(),
               "translation": vector3(), "rotation": quaternion()}),
        &[],
    );
    object(
        FRAME_TRANSFORMS,
        json!({"transforms": array(transform)}),
        &[],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_is_json_titled_by_its_name() {
        for name in [POINT_CLOUD, SCENE_UPDATE, POSES_IN_FRAME, FRAME_TRANSFORMS] {
            let text = schema_text(name).unwrap();
            let v: Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["title"], name);
            assert_eq!(v["type"], "object");
        }
        assert!(schema_text("foxglove.Unknown").is_none());
        let cloud: Value = serde_json::from_str(&schema_text(POINT_CLOUD).unwrap()).unwrap();
        assert_eq!(cloud["properties"]["data"]["contentEncoding"], "base64");
        let mut required: Vec<&str> = cloud["required"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .collect();
        required.sort_unstable();
        assert_eq!(
            required,
            [
                "data",
                "fields",
                "frame_id",
                "point_stride",
                "pose",
                "timestamp"
            ]
        );
    }
}
