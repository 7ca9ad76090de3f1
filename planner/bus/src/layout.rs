//! The byte layout of every sample, for clients in other languages and the test that holds
//! `clients/python/apf_bus.py` to it: size, iceoryx2 type name, and each field's offset.

use iceoryx2::prelude::ZeroCopySend;

use crate::{
    CommandSample, MapRect, MapSample, ObstacleSample, PoseSample, ScanSample, StatusSample,
    WireObstacle,
};

/// One sample type as it lies in shared memory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SampleLayout {
    /// The Rust type's name (`PoseSample`).
    pub name: &'static str,
    /// The name iceoryx2 matches services by (`apf::PoseSample`).
    pub type_name: &'static str,
    pub size: usize,
    pub align: usize,
    /// Each field: name, offset (bytes).
    pub fields: Vec<(&'static str, usize)>,
}

fn type_name_of<T: ZeroCopySend>() -> &'static str {
    #[allow(unsafe_code)]
    // SAFETY: `type_name` returns the name declared with `#[type_name]`; calling it has no
    // precondition (it is unsafe to implement, not to call).
    unsafe {
        <T as ZeroCopySend>::type_name()
    }
}

macro_rules! layout {
    ($ty:ident { $($field:ident),+ $(,)? }) => {
        SampleLayout {
            name: stringify!($ty),
            type_name: type_name_of::<$ty>(),
            size: std::mem::size_of::<$ty>(),
            align: std::mem::align_of::<$ty>(),
            fields: vec![$((stringify!($field), std::mem::offset_of!($ty, $field))),+],
        }
    };
}

/// Every sample type of the bus.
pub fn layouts() -> Vec<SampleLayout> {
    vec![
        layout!(PoseSample {
            sequence,
            sim_time,
            x,
            y,
            heading,
            vx,
            vy,
            v,
            omega,
            ended,
            _reserved
        }),
        layout!(WireObstacle {
            id,
            kind,
            vertex_count,
            _reserved,
            cx,
            cy,
            angle,
            ex,
            ey,
            vx,
            vy,
            vertices
        }),
        layout!(ObstacleSample {
            sequence,
            sim_time,
            count,
            overflow,
            obstacles
        }),
        layout!(MapRect { cx, cy, hx, hy }),
        layout!(MapSample {
            min,
            max,
            start,
            goal,
            radius,
            max_speed,
            goal_tolerance,
            dt,
            drive,
            map_cell_um,
            max_reverse_speed,
            max_turn_rate,
            max_accel,
            max_turn_accel,
            footprint_count,
            _reserved2,
            footprint,
            seed,
            count,
            overflow,
            rects
        }),
        layout!(ScanSample {
            sequence,
            sim_time,
            x,
            y,
            heading,
            mount,
            angle_min,
            angle_max,
            angle_increment,
            time_increment,
            scan_time,
            range_min,
            range_max,
            count,
            ranges
        }),
        layout!(CommandSample {
            answers,
            vx,
            vy,
            v,
            omega,
            mode,
            give_up,
            local_minima,
            mode_switches,
            virtual_targets,
            replans,
            compute_s
        }),
        layout!(StatusSample {
            sequence,
            mode,
            give_up,
            f_att,
            f_rep,
            f_total,
            has_virtual_target,
            key_point_count,
            virtual_target,
            key_points_dropped,
            rejected,
            key_points
        }),
    ]
}
