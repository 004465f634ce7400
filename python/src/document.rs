//! Dotted paths into the scene document (`camera.fov_deg`, `mesh[1].albedo`,
//! `sensor.emit[0].frequency_hz`: the field names of the scene file's error messages)
//! and the conversion of their values to and from Python. The document is edited in
//! place with `toml_edit`, so its comments and layout survive; whether the result is a
//! valid scene is for the scene parser to say, never this module.

use pyo3::exceptions::{PyIndexError, PyKeyError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use toml_edit::{Array, ArrayOfTables, DocumentMut, InlineTable, Item, Table, Value};

/// One step of a path: a key, or an index into an array.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    Key(String),
    Index(usize),
}

/// `camera.fov_deg` → [Key(camera), Key(fov_deg)]; `mesh[1].albedo` → [Key(mesh),
/// Index(1), Key(albedo)].
pub fn parse_path(path: &str) -> PyResult<Vec<Step>> {
    let bad = |why: &str| {
        PyValueError::new_err(format!(
            "scene path {path:?}: {why}; write keys joined by dots with array indices in \
             brackets, as scene errors name fields (\"camera.fov_deg\", \"mesh[1].albedo\")"
        ))
    };
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if key.is_empty() {
            return Err(bad("an empty key"));
        }
        if !key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(&format!("key {key:?} is not a bare TOML key")));
        }
        steps.push(Step::Key(key.to_owned()));
        while !rest.is_empty() {
            let Some(close) = rest.find(']').filter(|_| rest.starts_with('[')) else {
                return Err(bad(&format!("{rest:?} is not an index like [0]")));
            };
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| bad(&format!("{:?} is not an index ≥ 0", &rest[1..close])))?;
            steps.push(Step::Index(index));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

/// What a path leads to.
enum Node<'a> {
    Table(&'a Table),
    Tables(&'a ArrayOfTables),
    Value(&'a Value),
}

fn node_of(item: &Item) -> Option<Node<'_>> {
    match item {
        Item::None => None,
        Item::Table(t) => Some(Node::Table(t)),
        Item::ArrayOfTables(a) => Some(Node::Tables(a)),
        Item::Value(v) => Some(Node::Value(v)),
    }
}

fn child<'a>(node: Node<'a>, step: &Step) -> Option<Node<'a>> {
    match (node, step) {
        (Node::Table(t), Step::Key(k)) => t.get(k).and_then(node_of),
        (Node::Value(Value::InlineTable(t)), Step::Key(k)) => t.get(k).map(Node::Value),
        (Node::Tables(a), Step::Index(i)) => a.get(*i).map(Node::Table),
        (Node::Value(Value::Array(a)), Step::Index(i)) => a.get(*i).map(Node::Value),
        _ => None,
    }
}

fn shown(steps: &[Step]) -> String {
    let mut out = String::new();
    for s in steps {
        match s {
            Step::Key(k) if out.is_empty() => out.push_str(k),
            Step::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// The value at `path` as a Python object (tables become dicts, arrays lists); KeyError
/// where the document has nothing there.
pub fn get(py: Python<'_>, doc: &DocumentMut, path: &str) -> PyResult<Py<PyAny>> {
    let steps = parse_path(path)?;
    let mut node = Node::Table(doc.as_table());
    for (i, step) in steps.iter().enumerate() {
        node = child(node, step).ok_or_else(|| {
            PyKeyError::new_err(format!(
                "the scene file has no {} (looked up for {path:?})",
                shown(&steps[..=i])
            ))
        })?;
    }
    Ok(match node {
        Node::Table(t) => table_to_py(py, t)?,
        Node::Tables(a) => {
            let list = PyList::empty(py);
            for t in a.iter() {
                list.append(table_to_py(py, t)?)?;
            }
            list.into_any().unbind()
        }
        Node::Value(v) => value_to_py(py, v)?,
    })
}

fn table_to_py(py: Python<'_>, t: &Table) -> PyResult<Py<PyAny>> {
    let dict = PyDict::new(py);
    for (k, item) in t.iter() {
        let value = match node_of(item) {
            Some(Node::Table(t)) => table_to_py(py, t)?,
            Some(Node::Tables(a)) => {
                let list = PyList::empty(py);
                for t in a.iter() {
                    list.append(table_to_py(py, t)?)?;
                }
                list.into_any().unbind()
            }
            Some(Node::Value(v)) => value_to_py(py, v)?,
            None => continue,
        };
        dict.set_item(k, value)?;
    }
    Ok(dict.into_any().unbind())
}

fn value_to_py(py: Python<'_>, v: &Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Value::String(s) => s.value().into_pyobject(py)?.into_any().unbind(),
        Value::Integer(i) => i.value().into_pyobject(py)?.into_any().unbind(),
        Value::Float(f) => f.value().into_pyobject(py)?.into_any().unbind(),
        Value::Boolean(b) => PyBool::new(py, *b.value()).to_owned().into_any().unbind(),
        Value::Datetime(d) => d.value().to_string().into_pyobject(py)?.into_any().unbind(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for v in a.iter() {
                list.append(value_to_py(py, v)?)?;
            }
            list.into_any().unbind()
        }
        Value::InlineTable(t) => {
            let dict = PyDict::new(py);
            for (k, v) in t.iter() {
                dict.set_item(k, value_to_py(py, v)?)?;
            }
            dict.into_any().unbind()
        }
    })
}

/// A Python value as a TOML value. `float_like`: the value it replaces is a float, so
/// an int becomes a float (`scene["camera.fov_deg"] = 40` means 40.0).
pub fn to_value(obj: &Bound<'_, PyAny>, float_like: bool) -> PyResult<Value> {
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::from(b.is_true()));
    }
    // numpy's bool_ (its integers have kind "i" or "u").
    if let Ok(dtype) = obj.getattr("dtype")
        && dtype.getattr("kind")?.extract::<String>()? == "b"
        && obj.getattr("ndim")?.extract::<usize>()? == 0
    {
        return Ok(Value::from(obj.is_truthy()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(Value::from(obj.extract::<f64>()?));
    }
    // Python's int and whatever stands for one (numpy's integers: `__index__`).
    let int = match obj.is_instance_of::<PyInt>() {
        true => Some(obj.clone()),
        false => obj.call_method0("__index__").ok(),
    };
    if let Some(int) = int {
        if float_like {
            return Ok(Value::from(int.extract::<f64>()?));
        }
        return int.extract::<i64>().map(Value::from).map_err(|_| {
            PyValueError::new_err(format!(
                "{obj}: TOML integers are 64-bit signed (at most {})",
                i64::MAX
            ))
        });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::from(s.extract::<String>()?));
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        let mut t = InlineTable::new();
        for item in m.items()?.iter() {
            let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
            t.insert(k, to_value(&v, false)?);
        }
        return Ok(Value::InlineTable(t));
    }
    if obj.hasattr("__float__")? && !obj.hasattr("__len__")? {
        // numpy's float32 and other real numbers.
        return Ok(Value::from(obj.extract::<f64>()?));
    }
    if obj.is_none() {
        return Err(PyTypeError::new_err(
            "None has no TOML form (to remove a key, `del scene[path]` or set the key itself \
             to None)",
        ));
    }
    if let Ok(iter) = obj.try_iter() {
        // A list, tuple or numpy array: its elements keep their own types.
        let mut a = Array::new();
        for v in iter {
            a.push(to_value(&v?, float_like)?);
        }
        return Ok(Value::Array(a));
    }
    Err(PyTypeError::new_err(format!(
        "a {} has no TOML form; give a bool, int, float, str, list or dict",
        obj.get_type().name()?
    )))
}

/// A dict as a `[table]`, its dict values as sub-tables and lists of dicts as arrays of
/// tables (the file's usual layout).
fn to_table(obj: &Bound<'_, PyAny>) -> PyResult<Table> {
    let m = obj.cast::<PyMapping>()?;
    let mut t = Table::new();
    for item in m.items()?.iter() {
        let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
        t.insert(&k, to_item(&v, None)?);
    }
    Ok(t)
}

fn is_list_of_dicts(obj: &Bound<'_, PyAny>) -> PyResult<bool> {
    if !(obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>()) || obj.len()? == 0 {
        return Ok(false);
    }
    for v in obj.try_iter()? {
        if v?.cast::<PyMapping>().is_err() {
            return Ok(false);
        }
    }
    Ok(true)
}

/// `obj` as what stands under a key of a `[table]`, shaped like `old` where there is one.
fn to_item(obj: &Bound<'_, PyAny>, old: Option<&Item>) -> PyResult<Item> {
    let inline = matches!(old, Some(Item::Value(_)));
    if !inline && obj.cast::<PyMapping>().is_ok() {
        return Ok(Item::Table(to_table(obj)?));
    }
    if !inline && is_list_of_dicts(obj)? {
        let mut tables = ArrayOfTables::new();
        for v in obj.try_iter()? {
            tables.push(to_table(&v?)?);
        }
        return Ok(Item::ArrayOfTables(tables));
    }
    let old_value = old.and_then(Item::as_value);
    Ok(Item::Value(replacing(
        to_value(obj, is_float(old_value))?,
        old_value,
    )))
}

fn is_float(v: Option<&Value>) -> bool {
    match v {
        Some(Value::Float(_)) => true,
        // [0.0, 0.0, -1.0] given as [0, 0, -1].
        Some(Value::Array(a)) => a.iter().all(|v| v.is_float()) && !a.is_empty(),
        _ => false,
    }
}

/// `new` in the place of `old`: keeps the spacing and end-of-line comment around it.
fn replacing(mut new: Value, old: Option<&Value>) -> Value {
    if let Some(old) = old {
        *new.decor_mut() = old.decor().clone();
    }
    new
}

/// The container a path's last step acts on.
enum Parent<'a> {
    Table(&'a mut Table),
    Inline(&'a mut InlineTable),
    Tables(&'a mut ArrayOfTables),
    Array(&'a mut Array),
}

/// Walks to the parent of the path's last step; with `create`, missing tables on the
/// way are added (`integrator.max_bounces` in a file without `[integrator]`).
fn parent<'a>(doc: &'a mut DocumentMut, steps: &[Step], create: bool) -> PyResult<Parent<'a>> {
    let mut node = Parent::Table(doc.as_table_mut());
    for (i, step) in steps[..steps.len() - 1].iter().enumerate() {
        let here = || shown(&steps[..=i]);
        let missing = || PyKeyError::new_err(format!("the scene file has no {}", here()));
        let next_is_index = matches!(steps[i + 1], Step::Index(_));
        node = match (node, step) {
            (Parent::Table(t), Step::Key(k)) => {
                if create && !t.contains_key(k) {
                    t.insert(
                        k,
                        match next_is_index {
                            true => Item::ArrayOfTables(ArrayOfTables::new()),
                            false => Item::Table(Table::new()),
                        },
                    );
                }
                match t.get_mut(k).ok_or_else(missing)? {
                    Item::Table(t) => Parent::Table(t),
                    Item::ArrayOfTables(a) => Parent::Tables(a),
                    Item::Value(v) => value_parent(v, here)?,
                    Item::None => return Err(not_container(&here())),
                }
            }
            (Parent::Inline(t), Step::Key(k)) => {
                if create && !t.contains_key(k) {
                    t.insert(
                        k,
                        match next_is_index {
                            true => Value::Array(Array::new()),
                            false => Value::InlineTable(InlineTable::new()),
                        },
                    );
                }
                value_parent(t.get_mut(k).ok_or_else(missing)?, here)?
            }
            (Parent::Tables(a), Step::Index(j)) => {
                Parent::Table(a.get_mut(*j).ok_or_else(|| out_of_range(&here()))?)
            }
            (Parent::Array(a), Step::Index(j)) => {
                value_parent(a.get_mut(*j).ok_or_else(|| out_of_range(&here()))?, here)?
            }
            _ => return Err(wrong_step(&here())),
        };
    }
    Ok(node)
}

/// A value as the container a further step goes into (`here`: the path to it, for the
/// error): an inline table or an array; anything else holds no further step.
fn value_parent<'a>(v: &'a mut Value, here: impl Fn() -> String) -> PyResult<Parent<'a>> {
    match v {
        Value::InlineTable(t) => Ok(Parent::Inline(t)),
        Value::Array(a) => Ok(Parent::Array(a)),
        _ => Err(not_container(&here())),
    }
}

fn not_container(at: &str) -> PyErr {
    PyKeyError::new_err(format!("{at} holds a value, not a table or an array"))
}

fn out_of_range(at: &str) -> PyErr {
    PyIndexError::new_err(format!("the scene file has no {at}"))
}

fn wrong_step(at: &str) -> PyErr {
    PyKeyError::new_err(format!(
        "{at}: a table is indexed by key (.name) and an array by position ([i])"
    ))
}

/// Sets `path` to `obj` (None removes it). Index `len` of an array appends.
pub fn set(doc: &mut DocumentMut, path: &str, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    if obj.is_none() {
        return remove(doc, path).or_else(|e| {
            if e.is_instance_of::<PyKeyError>(obj.py()) {
                Ok(())
            } else {
                Err(e)
            }
        });
    }
    let steps = parse_path(path)?;
    let at = shown(&steps);
    match (
        parent(doc, &steps, true)?,
        steps.last().expect("a path has a step"),
    ) {
        (Parent::Table(t), Step::Key(k)) => {
            let item = to_item(obj, t.get(k))?;
            t.insert(k, item);
        }
        (Parent::Inline(t), Step::Key(k)) => {
            let old = t.get(k);
            let value = replacing(to_value(obj, is_float(old))?, old);
            t.insert(k, value);
        }
        (Parent::Tables(a), Step::Index(i)) => {
            let mut table = to_table(obj)
                .map_err(|_| PyTypeError::new_err(format!("{at} is a [[table]]: give a dict")))?;
            // In the file where the entry it replaces (and with its comments), or after
            // the last entry.
            if let Some(old) = a.get(*i) {
                table.set_position(old.position());
                *table.decor_mut() = old.decor().clone();
            } else if let Some(last) = a.get(i.wrapping_sub(1)) {
                table.set_position(last.position());
            }
            match *i {
                i if i < a.len() => {
                    a.replace(i, table);
                }
                i if i == a.len() => a.push(table),
                _ => return Err(out_of_range(&at)),
            }
        }
        (Parent::Array(a), Step::Index(i)) => {
            let old = a.get(*i);
            let value = replacing(to_value(obj, is_float(old))?, old);
            match *i {
                i if i < a.len() => {
                    a.replace_formatted(i, value);
                }
                i if i == a.len() => a.push_formatted(value),
                _ => return Err(out_of_range(&at)),
            }
        }
        _ => return Err(wrong_step(&at)),
    }
    Ok(())
}

/// Removes `path`; KeyError where there is nothing.
pub fn remove(doc: &mut DocumentMut, path: &str) -> PyResult<()> {
    let steps = parse_path(path)?;
    let at = shown(&steps);
    let missing = || PyKeyError::new_err(format!("the scene file has no {at}"));
    match (
        parent(doc, &steps, false)?,
        steps.last().expect("a path has a step"),
    ) {
        (Parent::Table(t), Step::Key(k)) => t.remove(k).map(drop).ok_or_else(missing),
        (Parent::Inline(t), Step::Key(k)) => t.remove(k).map(drop).ok_or_else(missing),
        (Parent::Tables(a), Step::Index(i)) if *i < a.len() => {
            a.remove(*i);
            Ok(())
        }
        (Parent::Array(a), Step::Index(i)) if *i < a.len() => {
            a.remove(*i);
            Ok(())
        }
        (Parent::Tables(_) | Parent::Array(_), Step::Index(_)) => Err(missing()),
        _ => Err(wrong_step(&at)),
    }
}
