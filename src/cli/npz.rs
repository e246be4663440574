//! Reading the arrays of an `.npz` archive (`evaluate-npz`, `gplvm`).

/// An `.npz` archive being read.
pub(super) type Npz = npyz::npz::NpzArchive<std::io::BufReader<std::fs::File>>;

/// One array as f64 with its shape; integer arrays (4 or 8 bytes) are converted.
pub(super) fn read_f64(npz: &mut Npz, name: &str) -> anyhow::Result<(Vec<u64>, Vec<f64>)> {
    let arr = npz
        .by_name(name)
        .map_err(|e| anyhow::anyhow!("{name}: {e}"))?
        .ok_or_else(|| anyhow::anyhow!("no array `{name}`"))?;
    let shape = arr.shape().to_vec();
    let int_size = match arr.dtype() {
        npyz::DType::Plain(t) if t.type_char() == npyz::TypeChar::Int => Some(t.size_field()),
        _ => None,
    };
    let data = match int_size {
        Some(4) => arr
            .into_vec::<i32>()
            .map(|v| v.into_iter().map(f64::from).collect()),
        Some(_) => arr
            .into_vec::<i64>()
            .map(|v| v.into_iter().map(|x| x as f64).collect()),
        None => arr.into_vec::<f64>(),
    }
    .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    Ok((shape, data))
}
