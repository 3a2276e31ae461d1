//! Safetensors checkpoints holding several named networks plus string metadata.
//!
//! Tensor names are `{net}.{layer}.weight` (F32, `[out, in]`) and `{net}.{layer}.bias`
//! (F32, `[out]`) with layers numbered 0, 1, 2, ... so numpy/PyTorch can read them
//! directly (a PyTorch `nn.Sequential` with Tanh modules numbers its Linear layers
//! 0, 2, 4, so loading into one needs a key remap).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use anyhow::{anyhow, bail, ensure, Result};
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};

use super::mlp::Mlp;

/// What [`load_safetensors`] returns: the networks sorted by name, and the metadata.
pub type LoadedCheckpoint = (Vec<(String, Mlp)>, BTreeMap<String, String>);

/// Writes `nets` and `metadata` to `path` as one safetensors file. The data goes to a
/// temporary file in the same directory which is synced and then renamed over `path`,
/// so `path` only ever holds a complete file.
///
/// Errors if a net name is empty or repeated, or on any I/O failure.
pub fn save_safetensors(
    path: &Path,
    nets: &[(&str, &Mlp)],
    metadata: &BTreeMap<String, String>,
) -> Result<()> {
    for (name, net) in nets {
        ensure!(
            net.params().iter().all(|p| p.is_finite()),
            "cannot save networks to {}: network '{name}' has weights that are NaN or infinite (the training diverged)",
            path.display()
        );
    }
    let bytes = serialize(nets, metadata)
        .map_err(|e| anyhow!("cannot save networks to {}: {e:#}", path.display()))?;
    crate::io::write_atomic(path, &bytes)
}

/// Reads a file written by [`save_safetensors`] (or any safetensors file following the
/// same naming). Returns the networks sorted by name, with sizes reconstructed from the
/// tensor shapes, and the metadata (empty if the file has none).
///
/// Errors, naming the file, if it cannot be read, is larger than
/// [`crate::limits::MAX_MODEL_BYTES`], is not a valid or complete safetensors file,
/// contains tensors outside the naming scheme or not F32, a network has missing layers or
/// inconsistent shapes, or a weight is NaN or infinite.
pub fn load_safetensors(path: &Path) -> Result<LoadedCheckpoint> {
    let bytes = crate::io::read_bounded(path, crate::limits::MAX_MODEL_BYTES)?;
    let loaded = deserialize(&bytes)
        .map_err(|e| anyhow!("cannot load networks from {}: {e:#}", path.display()))?;
    for (name, net) in &loaded.0 {
        ensure!(
            net.params().iter().all(|p| p.is_finite()),
            "cannot load networks from {}: network '{name}' has weights that are NaN or infinite (a diverged training or a damaged file)",
            path.display()
        );
    }
    Ok(loaded)
}

fn serialize(nets: &[(&str, &Mlp)], metadata: &BTreeMap<String, String>) -> Result<Vec<u8>> {
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (i, (name, net)) in nets.iter().enumerate() {
        ensure!(!name.is_empty(), "network names must not be empty");
        ensure!(
            nets[..i].iter().all(|(other, _)| other != name),
            "network name '{name}' appears twice"
        );
        for layer in 0..net.n_layers() {
            let (weight, bias) = net.layer_weight_and_bias(layer);
            let (n_in, n_out) = (net.sizes()[layer], net.sizes()[layer + 1]);
            tensors.push((
                format!("{name}.{layer}.weight"),
                vec![n_out, n_in],
                le_bytes(weight),
            ));
            tensors.push((format!("{name}.{layer}.bias"), vec![n_out], le_bytes(bias)));
        }
    }
    let views = tensors
        .iter()
        .map(|(name, shape, data)| {
            Ok((
                name.as_str(),
                TensorView::new(Dtype::F32, shape.clone(), data)?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    let metadata: Option<HashMap<String, String>> = if metadata.is_empty() {
        None
    } else {
        Some(
            metadata
                .iter()
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        )
    };
    with_sorted_header(safetensors::serialize(views, &metadata)?)
}

/// safetensors writes the metadata in hash-map order, which differs from
/// run to run: the same weights would make a different file each time.
/// Rewriting the header with every key sorted (the same JSON text in
/// another order, so the same length and data offsets) makes the file a
/// function of its contents.
fn with_sorted_header(mut bytes: Vec<u8>) -> Result<Vec<u8>> {
    let length = u64::from_le_bytes(bytes[..8].try_into()?) as usize;
    let header = 8..8 + length;
    let parsed: serde_json::Value = serde_json::from_slice(&bytes[header.clone()])?;
    let sorted = serde_json::to_vec(&parsed)?;
    ensure!(
        sorted.len() <= length,
        "the sorted header is longer than safetensors' own"
    );
    let (text, padding) = bytes[header].split_at_mut(sorted.len());
    text.copy_from_slice(&sorted);
    padding.fill(b' ');
    Ok(bytes)
}

fn le_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The weight and bias tensors found in the file for one layer of one network.
#[derive(Default)]
struct FoundLayer<'a> {
    weight: Option<TensorView<'a>>,
    bias: Option<TensorView<'a>>,
}

fn deserialize(bytes: &[u8]) -> Result<LoadedCheckpoint> {
    let (_, header) = SafeTensors::read_metadata(bytes)
        .map_err(|e| anyhow!("not a valid safetensors file (or truncated): {e}"))?;
    let metadata: BTreeMap<String, String> = header
        .metadata()
        .iter()
        .flatten()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let file = SafeTensors::deserialize(bytes)
        .map_err(|e| anyhow!("not a valid safetensors file (or truncated): {e}"))?;

    let mut found: BTreeMap<String, BTreeMap<usize, FoundLayer>> = BTreeMap::new();
    for (name, view) in file.tensors() {
        let (net, layer, is_weight) = parse_tensor_name(&name).ok_or_else(|| {
            anyhow!(
                "tensor '{name}' is not named {{net}}.{{layer}}.weight or {{net}}.{{layer}}.bias"
            )
        })?;
        ensure!(
            view.dtype() == Dtype::F32,
            "tensor '{name}' is {:?}, expected F32",
            view.dtype()
        );
        let slot = found
            .entry(net.to_owned())
            .or_default()
            .entry(layer)
            .or_default();
        if is_weight {
            slot.weight = Some(view);
        } else {
            slot.bias = Some(view);
        }
    }

    let nets = found
        .into_iter()
        .map(|(net, layers)| {
            let mlp = assemble(&net, &layers)?;
            Ok((net, mlp))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((nets, metadata))
}

/// Splits `{net}.{layer}.{weight|bias}`; the net name may itself contain dots.
fn parse_tensor_name(name: &str) -> Option<(&str, usize, bool)> {
    let mut parts = name.rsplitn(3, '.');
    let is_weight = match parts.next()? {
        "weight" => true,
        "bias" => false,
        _ => return None,
    };
    let index_text = parts.next()?;
    let index: usize = index_text.parse().ok()?;
    // Reject spellings like "01" or "+1" that would alias another layer's name.
    if index.to_string() != index_text {
        return None;
    }
    let net = parts.next().filter(|net| !net.is_empty())?;
    Some((net, index, is_weight))
}

fn assemble(net: &str, layers: &BTreeMap<usize, FoundLayer>) -> Result<Mlp> {
    let mut sizes = Vec::new();
    let mut params = Vec::new();
    for (expected_index, (&index, found)) in layers.iter().enumerate() {
        ensure!(
            index == expected_index,
            "network '{net}' has no layer {expected_index} but has layer {index}"
        );
        let weight = found
            .weight
            .as_ref()
            .ok_or_else(|| anyhow!("network '{net}' layer {index} has a bias but no weight"))?;
        let bias = found
            .bias
            .as_ref()
            .ok_or_else(|| anyhow!("network '{net}' layer {index} has a weight but no bias"))?;
        let (weight_shape, bias_shape) = (weight.shape(), bias.shape());
        let &[n_out, n_in] = weight_shape else {
            bail!("network '{net}' layer {index} weight has shape {weight_shape:?}, expected [out, in]");
        };
        ensure!(
            bias_shape == [n_out],
            "network '{net}' layer {index} bias has shape {bias_shape:?}, expected [{n_out}]"
        );
        match sizes.last() {
            None => sizes.push(n_in),
            Some(&previous_out) => ensure!(
                previous_out == n_in,
                "network '{net}' layer {index} takes {n_in} inputs but layer {} has {previous_out} outputs",
                index - 1
            ),
        }
        sizes.push(n_out);
        for view in [weight, bias] {
            // Tensor data need not be 4-byte aligned inside the file, so decode bytewise.
            params.extend(
                view.data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            );
        }
    }
    Mlp::from_params(&sizes, params).map_err(|e| anyhow!("network '{net}': {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;
    use std::fs;

    fn sample_nets() -> (Mlp, Mlp) {
        let mut rng = Pcg64::seed_from_u64(5);
        let mut policy = Mlp::new(&[60, 64, 64, 13], 0.01, &mut rng);
        // Values a lossy encoding would not preserve bit for bit.
        policy.params_mut()[0] = -0.0;
        policy.params_mut()[1] = f32::from_bits(1); // smallest subnormal
        policy.params_mut()[2] = f32::MIN_POSITIVE;
        policy.params_mut()[3] = f32::MAX;
        let value = Mlp::new(&[60, 64, 64, 1], 1.0, &mut rng);
        (policy, value)
    }

    /// Name, dtype and shape of a zero-filled tensor.
    type RawTensor<'a> = (&'a str, Dtype, Vec<usize>);

    fn raw_file(tensors: &[RawTensor]) -> Vec<u8> {
        let data: Vec<Vec<u8>> = tensors
            .iter()
            .map(|(_, dtype, shape)| vec![0u8; shape.iter().product::<usize>() * dtype.size()])
            .collect();
        let views: Vec<_> = tensors
            .iter()
            .zip(&data)
            .map(|((name, dtype, shape), bytes)| {
                (
                    *name,
                    TensorView::new(*dtype, shape.clone(), bytes).unwrap(),
                )
            })
            .collect();
        safetensors::serialize(views, &None).unwrap()
    }

    fn load_error(dir: &Path, name: &str, bytes: &[u8]) -> String {
        let path = dir.join(name);
        fs::write(&path, bytes).unwrap();
        let message = format!("{}", load_safetensors(&path).unwrap_err());
        assert!(
            message.contains(&path.display().to_string()),
            "no file name in: {message}"
        );
        message
    }

    #[test]
    fn the_same_networks_and_metadata_make_the_same_bytes() {
        let (policy, value) = sample_nets();
        let metadata: BTreeMap<String, String> =
            ["seed", "layout", "agent", "format", "containers"]
                .iter()
                .map(|k| (k.to_string(), format!("{k} value")))
                .collect();
        let nets = [("policy", &policy), ("value", &value)];
        let first = serialize(&nets, &metadata).unwrap();
        // Each serialization hashes with a new random state: five orders
        // of five keys all equal by chance has odds below 1 in 10^8.
        for _ in 0..5 {
            assert_eq!(serialize(&nets, &metadata).unwrap(), first);
        }
        let length = u64::from_le_bytes(first[..8].try_into().unwrap()) as usize;
        let header = std::str::from_utf8(&first[8..8 + length]).unwrap();
        let keys = [
            "\"agent\"",
            "\"containers\"",
            "\"format\"",
            "\"layout\"",
            "\"seed\"",
        ];
        let at: Vec<usize> = keys.iter().map(|k| header.find(k).unwrap()).collect();
        assert!(
            at.windows(2).all(|w| w[0] < w[1]),
            "metadata keys sorted: {header:.200}"
        );
        let (nets, loaded) = deserialize(&first).unwrap();
        assert_eq!(loaded, metadata);
        assert_eq!(nets.len(), 2);
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("agent.safetensors");
        let (policy, value) = sample_nets();
        let metadata: BTreeMap<String, String> = [
            ("env".to_owned(), "bunker-v1".to_owned()),
            ("global_step".to_owned(), "123456".to_owned()),
            ("note".to_owned(), "äöü \"quoted\"".to_owned()),
        ]
        .into();
        // Given in non-sorted order; loading returns them sorted by name.
        save_safetensors(&path, &[("value", &value), ("policy", &policy)], &metadata).unwrap();

        let (nets, loaded_metadata) = load_safetensors(&path).unwrap();
        assert_eq!(loaded_metadata, metadata);
        let names: Vec<&str> = nets.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["policy", "value"]);
        for ((_, loaded), original) in nets.iter().zip([&policy, &value]) {
            assert_eq!(loaded.sizes(), original.sizes());
            let bits = |net: &Mlp| net.params().iter().map(|p| p.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(loaded), bits(original));
        }
        // Only the final file remains: the temporary was renamed away.
        let entries: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(entries, ["agent.safetensors"]);
    }

    #[test]
    fn weights_that_are_not_finite_are_neither_saved_nor_loaded() {
        let dir = tempfile::tempdir().unwrap();
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let (mut policy, value) = sample_nets();
            policy.params_mut()[7] = bad;
            let path = dir.path().join("bad.safetensors");
            let refused = save_safetensors(&path, &[("policy", &policy)], &BTreeMap::new());
            assert!(
                refused.unwrap_err().to_string().contains("NaN or infinite"),
                "{bad}"
            );
            assert!(!path.exists(), "nothing written for {bad}");
            // The same weights written by another program are refused on load.
            let bytes =
                serialize(&[("policy", &policy), ("value", &value)], &BTreeMap::new()).unwrap();
            let message = load_error(dir.path(), "foreign.safetensors", &bytes);
            assert!(message.contains("NaN or infinite"), "{message}");
        }
    }

    #[test]
    fn file_uses_pytorch_names_and_shapes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("agent.safetensors");
        let (policy, _) = sample_nets();
        save_safetensors(&path, &[("actor", &policy)], &BTreeMap::new()).unwrap();
        let bytes = fs::read(&path).unwrap();
        let file = SafeTensors::deserialize(&bytes).unwrap();
        let mut names: Vec<&String> = file.names();
        names.sort();
        assert_eq!(
            names,
            [
                "actor.0.bias",
                "actor.0.weight",
                "actor.1.bias",
                "actor.1.weight",
                "actor.2.bias",
                "actor.2.weight"
            ]
        );
        let weight = file.tensor("actor.0.weight").unwrap();
        assert_eq!(
            (weight.dtype(), weight.shape()),
            (Dtype::F32, &[64, 60][..])
        );
        assert_eq!(file.tensor("actor.2.bias").unwrap().shape(), [13]);
        let (nets, metadata) = load_safetensors(&path).unwrap();
        assert!(metadata.is_empty());
        assert_eq!(nets.len(), 1);
    }

    #[test]
    fn overwriting_replaces_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.safetensors");
        let (policy, value) = sample_nets();
        save_safetensors(&path, &[("net", &policy)], &BTreeMap::new()).unwrap();
        save_safetensors(&path, &[("net", &value)], &BTreeMap::new()).unwrap();
        let (nets, _) = load_safetensors(&path).unwrap();
        assert_eq!(nets[0].1.sizes(), value.sizes());
    }

    #[test]
    fn save_rejects_bad_names_without_touching_the_target() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.safetensors");
        let (policy, _) = sample_nets();
        assert!(save_safetensors(&path, &[("", &policy)], &BTreeMap::new()).is_err());
        let error = save_safetensors(&path, &[("p", &policy), ("p", &policy)], &BTreeMap::new())
            .unwrap_err();
        assert!(error.to_string().contains("appears twice"), "{error}");
        assert!(!path.exists());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn truncated_and_corrupted_files_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("good.safetensors");
        let (policy, _) = sample_nets();
        save_safetensors(&path, &[("policy", &policy)], &BTreeMap::new()).unwrap();
        let good = fs::read(&path).unwrap();

        for cut in [0, 4, 8, 20, good.len() / 2, good.len() - 1] {
            let message = load_error(dir.path(), "cut.safetensors", &good[..cut]);
            assert!(message.contains("not a valid safetensors"), "{message}");
        }
        let mut corrupted_header = good.clone();
        corrupted_header[10] = 0xff;
        load_error(dir.path(), "header.safetensors", &corrupted_header);
        let mut huge_length = good.clone();
        huge_length[..8].copy_from_slice(&u64::MAX.to_le_bytes());
        load_error(dir.path(), "length.safetensors", &huge_length);
        load_error(
            dir.path(),
            "text.safetensors",
            b"this is not a safetensors file at all",
        );

        let missing = dir.path().join("missing.safetensors");
        let message = load_safetensors(&missing).unwrap_err().to_string();
        assert!(message.contains("missing.safetensors"), "{message}");
    }

    #[test]
    fn missing_layers_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let gap = raw_file(&[
            ("p.0.weight", Dtype::F32, vec![4, 3]),
            ("p.0.bias", Dtype::F32, vec![4]),
            ("p.2.weight", Dtype::F32, vec![2, 4]),
            ("p.2.bias", Dtype::F32, vec![2]),
        ]);
        let message = load_error(dir.path(), "gap.safetensors", &gap);
        assert!(message.contains("no layer 1"), "{message}");

        let no_bias = raw_file(&[("p.0.weight", Dtype::F32, vec![4, 3])]);
        let message = load_error(dir.path(), "no-bias.safetensors", &no_bias);
        assert!(message.contains("no bias"), "{message}");

        let no_weight = raw_file(&[("p.0.bias", Dtype::F32, vec![4])]);
        let message = load_error(dir.path(), "no-weight.safetensors", &no_weight);
        assert!(message.contains("no weight"), "{message}");
    }

    #[test]
    fn inconsistent_shapes_and_foreign_tensors_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, Vec<RawTensor>, &str); 6] = [
            (
                "chain",
                vec![
                    ("p.0.weight", Dtype::F32, vec![4, 3]),
                    ("p.0.bias", Dtype::F32, vec![4]),
                    ("p.1.weight", Dtype::F32, vec![2, 5]),
                    ("p.1.bias", Dtype::F32, vec![2]),
                ],
                "takes 5 inputs but layer 0 has 4 outputs",
            ),
            (
                "bias",
                vec![
                    ("p.0.weight", Dtype::F32, vec![4, 3]),
                    ("p.0.bias", Dtype::F32, vec![3]),
                ],
                "bias has shape [3]",
            ),
            (
                "rank",
                vec![
                    ("p.0.weight", Dtype::F32, vec![12]),
                    ("p.0.bias", Dtype::F32, vec![4]),
                ],
                "weight has shape [12]",
            ),
            (
                "dtype",
                vec![
                    ("p.0.weight", Dtype::F64, vec![4, 3]),
                    ("p.0.bias", Dtype::F32, vec![4]),
                ],
                "expected F32",
            ),
            (
                "name",
                vec![("optimizer_state", Dtype::F32, vec![4])],
                "is not named",
            ),
            (
                "zero",
                vec![
                    ("p.0.weight", Dtype::F32, vec![0, 3]),
                    ("p.0.bias", Dtype::F32, vec![0]),
                ],
                "must be positive",
            ),
        ];
        for (label, tensors, expected) in cases {
            let message = load_error(
                dir.path(),
                &format!("{label}.safetensors"),
                &raw_file(&tensors),
            );
            assert!(message.contains(expected), "{label}: {message}");
        }
    }

    #[test]
    fn tensor_names_parse_with_dotted_net_names() {
        assert_eq!(
            parse_tensor_name("agent.actor.3.weight"),
            Some(("agent.actor", 3, true))
        );
        assert_eq!(parse_tensor_name("v.0.bias"), Some(("v", 0, false)));
        assert_eq!(parse_tensor_name("v.01.bias"), None);
        assert_eq!(parse_tensor_name(".0.bias"), None);
        assert_eq!(parse_tensor_name("v.0.gamma"), None);
        assert_eq!(parse_tensor_name("0.bias"), None);
    }
}
