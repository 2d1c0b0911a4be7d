//! The render phase of an export ([`super::export`]): per leg, in folder order, the digital
//! twin's poses of every sample, then for every exported sample its frame and mask (when frames
//! are rendered), its label and its `poses.csv` line, then the leg's two job files and its
//! summary.
//!
//! Poses are in the facility frame F ([m], rotations `C_F*`), from FK of the mapped joints on
//! the row's rail position ([`crate::mapping::payload_poses_on_rail`]); the lamp direction is
//! the lamp axis `s_F` (collimated). Labels carry metres and radians, `poses.csv` and the jobs
//! degrees; exposure factors are relative to the reference exposure at `d_ref`.

use super::export::{Collected, Export};
use super::load::LegInput;
use super::masks::{self, FrameImages};
use super::{
    file_stem, frame_render_options, job_file, job_name, write_classes, DatasetError, ExportOptions, FrameLabel,
    ImageLabel, JobPulses, LedLabel, LegExposure, LegSummary,
};
use crate::camera::{observe_shape, CameraModel, LedSpec, Observation, RenderOptions, Shape};
use crate::io::{create_dir_all, fmt_f64, write_atomic, write_json};
use crate::kinematics::Joints;
use crate::leg::LegModel;
use crate::products::{MappedPiece, TrajectoryRow};
use crate::raster::{render_scene, View};
use crate::roles::{Hemisphere, Robot};
use crate::rotation::{angle_between, matrix_to_quat, quat_wxyz, Pose};
use crate::scene::SceneRays;
use indicatif::ProgressBar;
use nalgebra::Vector3;
use std::path::Path;

/// The exposure of frame `k` of a piece whose target distance from the lamp follows a curve:
/// `(factor, d_k, d_ref)` ([`MappedPiece::exposure`], [`MappedPiece::distance`], `d(x3)`);
/// `None` on a constant-distance piece.
pub(super) fn frame_exposure(p: &MappedPiece, k: usize) -> Option<(f64, f64, f64)> {
    if !p.distance_moves() {
        return None;
    }
    let x = p.x?;
    Some((p.exposure(k), p.distance(k)?, p.facility.distance_of(x[2])))
}

/// The `exposure` section of camera.json: the model and, per piece whose distance follows a
/// curve, `d_ref`, the factors' range and every exported frame's factor.
pub(super) fn exposure_json(legs: &[serde_json::Value]) -> serde_json::Value {
    serde_json::json!({
        "model": "point-like lamp: the irradiance at the target falls as 1/d^2 with its distance d from the lamp; a frame at d needs exposure_factor = (d / d_ref)^2 times the reference exposure (the one at d_ref) for the reference brightness; d_ref = d(x3), the distance at both ends of the leg; legs not listed keep the reference exposure",
        "units": "lamp distances in metres (facility scale); exposure factors relative to the reference exposure",
        "legs": legs,
    })
}

fn v3a(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// What every frame of the export shares.
struct Shared<'e> {
    out: &'e Path,
    opts: &'e ExportOptions,
    camera: &'e CameraModel,
    /// The rays of the frames; `None`: no frames rendered (labels from [`observe_shape`]).
    rays: Option<&'e SceneRays>,
    any_moves: bool,
    pb: &'e ProgressBar,
}

/// One leg in the render phase: what its frames share and what they add up to.
struct LegFrames<'e> {
    /// The piece's model (the scene's arm and shapes), built once.
    model: LegModel,
    leg: &'e LegInput,
    shape: &'e Shape,
    stem: String,
    /// The lamp axis `s_F`.
    s_f: Vector3<f64>,
    /// The LEDs in T [m].
    leds: Vec<LedSpec>,
    /// Camera C and target T in F of every sample (the digital twin).
    twin: Vec<(Pose, Pose)>,
    /// Joints of the exported frames, per robot (the job positions).
    /// Every frame's joints of the camera arm and the mockup arm (role order).
    qs: [Vec<Joints>; 2],
    violations: Vec<String>,
    max_pe: Option<f64>,
    min_leds: usize,
    max_leds: usize,
    n_frames: usize,
    exposure: Option<LegExposure>,
    exposure_frames: Vec<serde_json::Value>,
}

impl<'e> LegFrames<'e> {
    /// The leg's LEDs (the options' pattern, or the default one on its scaled mockup) and the
    /// twin's poses of every sample (robot 1's base at the row's rail position: it moves when
    /// the rail follows a curve).
    fn new(leg: &'e LegInput, shape: &'e Shape, opts: &ExportOptions) -> Self {
        let fac = &leg.facility;
        let sol = &leg.solution;
        let a = fac.mockup.semi_axes;
        let semi = [a[0] * sol.scale, a[1] * sol.scale, a[2] * sol.scale];
        let leds = opts
            .leds
            .clone()
            .unwrap_or_else(|| LedSpec::pattern_on(shape, &LedSpec::default_pattern(semi), 0.01 * semi[2]));
        let model = LegModel::new(fac, sol.scale, sol.hemisphere);
        let twin: Vec<(Pose, Pose)> = leg
            .rows
            .iter()
            .map(|r| {
                let [q1, q2] = r.q(fac.roles);
                model.payload_poses(&q1, &q2, r.rail)
            })
            .collect();
        LegFrames {
            model,
            leg,
            shape,
            stem: file_stem(&sol.leg),
            s_f: fac.lamp_axis(),
            leds,
            twin,
            qs: [Vec::new(), Vec::new()],
            violations: Vec::new(),
            max_pe: Some(0.0),
            min_leds: usize::MAX,
            max_leds: 0,
            n_frames: 0,
            exposure: None,
            exposure_frames: Vec::new(),
        }
    }

    /// Largest difference between the twin's and the commanded poses over every sample:
    /// camera position [m], camera attitude [rad], target position, target attitude.
    fn pose_diffs(&self) -> [f64; 4] {
        let (mut dpc, mut dac, mut dpt, mut dat) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (r, (c, t)) in self.leg.rows.iter().zip(&self.twin) {
            let (rc, rt) = (r.camera(), r.target());
            dpc = dpc.max((c.p - rc.p).norm());
            dac = dac.max(angle_between(&c.r, &rc.r));
            dpt = dpt.max((t.p - rt.p).norm());
            dat = dat.max(angle_between(&t.r, &rt.r));
        }
        [dpc, dac, dpt, dat]
    }

    /// Frame `k` (named `name`) of a piece whose distance moves: the leg's exposure range and
    /// the frame's camera.json entry, and its render settings (the lamp's irradiance at the
    /// twin's target centre, and the factor's exposure); `None` (render with the options as
    /// they are) at a constant distance.
    fn exposure_render(
        &mut self,
        k: usize,
        name: &str,
        exposure: Option<(f64, f64, f64)>,
        base: &RenderOptions,
    ) -> Option<RenderOptions> {
        let (factor, d_k, d_ref) = exposure?;
        let tgt = &self.twin[k].1;
        let d = (self.leg.facility.lamp_position() - tgt.p).norm();
        let e = self.exposure.get_or_insert(LegExposure {
            lamp_distance_ref_m: d_ref,
            exposure_factor_min: factor,
            exposure_factor_max: factor,
            max_lamp_distance_diff_m: 0.0,
        });
        e.exposure_factor_min = e.exposure_factor_min.min(factor);
        e.exposure_factor_max = e.exposure_factor_max.max(factor);
        e.max_lamp_distance_diff_m = e.max_lamp_distance_diff_m.max((d - d_k).abs());
        self.exposure_frames.push(serde_json::json!({
            "filename": format!("{name}.png"),
            "sample": k,
            "lamp_distance_m": d_k,
            "exposure_factor": factor,
        }));
        Some(frame_render_options(base, d, d_ref, factor))
    }

    /// Frame `k`'s observation and, when frames are rendered, its frame and mask written (the
    /// scene of `--scene`; the mockup alone by default) with the label's image part; `None`
    /// when the frame is dropped (over `--max-occlusion`).
    fn observe(
        &self,
        cx: &Shared<'_>,
        k: usize,
        name: &str,
        render: &RenderOptions,
        acc: &mut Collected,
    ) -> Result<Option<(Observation, Option<ImageLabel>)>, DatasetError> {
        let (cam, tgt) = &self.twin[k];
        let Some(rays) = cx.rays else {
            return Ok(Some((observe_shape(cx.camera, cam, tgt, self.shape, &self.leds), None)));
        };
        let fac = &self.leg.facility;
        let row = &self.leg.rows[k];
        let q_mockup = row.q(fac.roles)[Robot::Mockup.index()];
        let scene = crate::scene::Scene::build(cx.opts.scene, &self.model, &q_mockup, row.rail, tgt);
        let threshold = fac.images.occlusion_threshold;
        let view = View {
            camera_pose: cam,
            target_pose: tgt,
            sun_dir: &self.s_f,
        };
        let (f, m) = render_scene(rays, render, &view, self.shape, &self.leds, &scene);
        match masks::frame_images(cx.out, name, f, &m, scene.kind, threshold, cx.opts.max_occlusion)? {
            FrameImages::Written(obs, il) => {
                acc.max_occluded = acc.max_occluded.max(il.occluded_fraction);
                if il.occlusion_flagged {
                    acc.flagged_occluded.push(name.to_string());
                }
                Ok(Some((*obs, Some(il))))
            }
            FrameImages::Dropped(il) => {
                acc.max_occluded = acc.max_occluded.max(il.occluded_fraction);
                acc.dropped_occluded.push(name.to_string());
                Ok(None)
            }
        }
    }

    /// Sample `k`'s joints outside their limits, as the summary lists them.
    fn check_joints(&mut self, k: usize, row: &TrajectoryRow) {
        let roles = self.leg.facility.roles;
        for (robot, q) in Robot::BOTH.into_iter().zip(row.q(roles)) {
            for (j, spec) in self.model.arm().spec.joints.iter().enumerate() {
                if q[j] < spec.lower || q[j] > spec.upper {
                    self.violations.push(format!(
                        "sample {k} robot {} joint {}: {:.4} deg outside [{:.4}, {:.4}] deg",
                        roles.number(robot),
                        j + 1,
                        q[j].to_degrees(),
                        spec.lower.to_degrees(),
                        spec.upper.to_degrees()
                    ));
                }
            }
        }
    }

    /// The label of frame `k` (named `name`): the SPEED+ pose `C_CT` and `r` (target origin in
    /// C [m], and at mission scale), the Sun in C, the phase angle [deg], the twin's poses in F,
    /// the exposure, the observation and the image part.
    fn label(
        &self,
        k: usize,
        name: &str,
        exposure: Option<(f64, f64, f64)>,
        obs: Observation,
        image: Option<ImageLabel>,
    ) -> FrameLabel {
        let (fac, sol) = (&self.leg.facility, &self.leg.solution);
        let row = &self.leg.rows[k];
        let (cam, tgt) = &self.twin[k];
        let s_f = self.s_f;
        let c_t = cam.inverse().compose(tgt);
        let r_c = c_t.p;
        let sun_c = cam.r.transpose() * s_f;
        let los = (cam.p - tgt.p).normalize();
        let phase = los.cross(&s_f).norm().atan2(los.dot(&s_f)).to_degrees();
        FrameLabel {
            filename: format!("{name}.png"),
            q_vbs2tango_true: quat_wxyz(&matrix_to_quat(&c_t.r)),
            r_vo2to_vbs_true: v3a(&r_c),
            r_vo2to_vbs_mission: v3a(&(r_c / sol.scale)),
            leg: sol.leg.clone(),
            feasible: sol.feasible,
            sample: k,
            t_mission: row.t_mission,
            t_facility: row.t_facility,
            sun_dir_cam: v3a(&sun_c),
            phase_deg: phase,
            phase_deg_mission: row.phase_deg,
            joints_robot1: row.q_lab()[0],
            joints_robot2: row.q_lab()[1],
            camera_position_facility: v3a(&cam.p),
            camera_quaternion_facility: quat_wxyz(&matrix_to_quat(&cam.r)),
            target_position_facility: v3a(&tgt.p),
            target_quaternion_facility: quat_wxyz(&matrix_to_quat(&tgt.r)),
            length_scale: sol.scale,
            lamp_position_facility: fac.lamp.position,
            lamp_axis_facility: fac.lamp_axis().into(),
            rail_position: fac.rail.position,
            exposure_factor: exposure.map(|e| e.0),
            lamp_distance_m: exposure.map(|e| e.1),
            lamp_distance_ref_m: exposure.map(|e| e.2),
            centre_px: obs.centre_px,
            pointing_error_px: obs.pointing_error_px,
            leds: obs
                .leds
                .iter()
                .map(|l| LedLabel {
                    index: l.index,
                    px: l.pixel,
                    visible: l.visible,
                })
                .collect(),
            image,
        }
    }

    /// Frame `k`'s line of `poses.csv`: joints [deg], the twin's poses in F and, when some
    /// leg's distance moves, the lamp distance [m] and the exposure factor (1 at a constant
    /// distance).
    fn pose_row(
        &self,
        label: &FrameLabel,
        k: usize,
        exposure: Option<(f64, f64, f64)>,
        any_moves: bool,
    ) -> Vec<String> {
        let row = &self.leg.rows[k];
        let mut pr = vec![
            label.filename.clone(),
            self.leg.solution.leg.clone(),
            k.to_string(),
            fmt_f64(row.t_mission),
            fmt_f64(row.t_facility),
        ];
        pr.extend(row.q_lab().iter().flatten().map(|q| fmt_f64(q.to_degrees())));
        pr.extend(
            label
                .camera_position_facility
                .iter()
                .chain(&label.camera_quaternion_facility)
                .map(|v| fmt_f64(*v)),
        );
        pr.extend(
            label
                .target_position_facility
                .iter()
                .chain(&label.target_quaternion_facility)
                .map(|v| fmt_f64(*v)),
        );
        if any_moves {
            let (d, factor) = match exposure {
                Some((factor, d_k, _)) => (Some(d_k), factor),
                None => (self.leg.piece.distance(k), 1.0),
            };
            pr.push(d.map(fmt_f64).unwrap_or_default());
            pr.push(fmt_f64(factor));
        }
        pr
    }

    /// Export sample `k`: its frame and mask (unless dropped), its label file, its `poses.csv`
    /// line and its job positions.
    fn frame(&mut self, cx: &Shared<'_>, k: usize, acc: &mut Collected) -> Result<(), DatasetError> {
        let name = format!("{}_{k:05}", self.stem);
        let exposure = frame_exposure(&self.leg.piece, k);
        let frame_render = self.exposure_render(k, &name, exposure, &cx.opts.render);
        let render = frame_render.as_ref().unwrap_or(&cx.opts.render);
        let Some((obs, image)) = self.observe(cx, k, &name, render, acc)? else {
            cx.pb.inc(1);
            return Ok(());
        };
        self.max_pe = match (self.max_pe, obs.pointing_error_px) {
            (Some(m), Some(e)) => Some(m.max(e)),
            _ => None,
        };
        let nv = obs.leds.iter().filter(|l| l.visible).count();
        self.min_leds = self.min_leds.min(nv);
        self.max_leds = self.max_leds.max(nv);
        let leg = self.leg;
        let row = &leg.rows[k];
        self.check_joints(k, row);
        let label = self.label(k, &name, exposure, obs, image);
        write_json(&cx.out.join("labels").join(format!("{name}.json")), &label)?;
        acc.pose_rows.push(self.pose_row(&label, k, exposure, cx.any_moves));
        acc.labels.push(label);
        for (qs, q) in self.qs.iter_mut().zip(row.q(self.leg.facility.roles)) {
            qs.push(q);
        }
        self.n_frames += 1;
        cx.pb.inc(1);
        Ok(())
    }

    /// The comments of robot `robot`'s job (`count` positions): the leg, the frames, the rail
    /// (on the robot it carries) and the exposure range (robot 1) or the plug's pole (robot 2).
    fn job_comments(&self, robot: Robot, count: usize, every: usize) -> Vec<String> {
        let (fac, sol) = (&self.leg.facility, &self.leg.solution);
        let stem = &self.stem;
        let mut comments = vec![
            format!("LEG {} ROBOT {}", sol.leg, fac.roles.number(robot)),
            format!("{} POSES, EVERY {}", count, every),
            format!("FRAMES {stem}_NNNNN (K=SAMPLE)"),
        ];
        if robot == fac.rail_robot() {
            comments.push(format!("RAIL AT {:.4} M (NOT IN JOB)", fac.rail.position));
        }
        if robot == Robot::Camera {
            comments.push("CARRIES THE CAMERA".into());
            if let Some(e) = &self.exposure {
                comments.push(format!(
                    "EXPOSURE X {:.3} TO {:.3}",
                    e.exposure_factor_min, e.exposure_factor_max
                ));
                comments.push("PER FRAME: POSES.CSV".into());
            }
        } else {
            comments.push("CARRIES THE MOCKUP".into());
            comments.push(format!(
                "PLUG ON {} POLE",
                match sol.hemisphere {
                    Hemisphere::North => "SOUTH",
                    Hemisphere::South => "NORTH",
                }
            ));
        }
        comments
    }

    /// Write the leg's two job files (`jobs/<stem>_R<i>.JBI`) with the one pulse setting, the
    /// facility's `[controller]` table (placeholders marked); their paths and whether the
    /// pulses are placeholders. A cell of another vendor's arms gets no job (empty paths): INFORM
    /// runs on Yaskawa controllers.
    fn write_jobs(&self, cx: &Shared<'_>) -> Result<([String; 2], bool), DatasetError> {
        let (fac, sol) = (&self.leg.facility, &self.leg.solution);
        if fac.arm_preset().vendor != "Yaskawa" {
            return Ok((Default::default(), false));
        }
        let (calibration, placeholder) =
            crate::robot::pulses::check(fac.controller.as_ref(), true).map_err(|e| DatasetError::Invalid {
                path: self.leg.facility_path.clone(),
                message: e.to_string(),
            })?;
        let mut jobs = [String::new(), String::new()];
        for (i, qs) in self.qs.iter().enumerate() {
            let robot = Robot::BOTH[i];
            let comments = self.job_comments(robot, qs.len(), cx.opts.every);
            let pulses = JobPulses {
                calibration: &calibration,
                roles: fac.roles,
                robot,
                placeholder: placeholder.as_deref(),
            };
            let text = job_file(
                &job_name(&sol.leg, fac.roles.number(robot)),
                qs,
                &fac.job,
                &pulses,
                cx.opts.dwell_s,
                &comments,
            )
            .map_err(|e| DatasetError::Job {
                path: self.leg.facility_path.clone(),
                source: e,
            })?;
            let rel = format!("jobs/{}_R{}.JBI", self.stem, fac.roles.number(robot));
            write_atomic(&cx.out.join(&rel), text.as_bytes())?;
            jobs[i] = rel;
        }
        Ok((jobs, placeholder.is_some()))
    }

    /// The leg's summary (with its job files `jobs`) and, when its distance moves, its
    /// camera.json exposure entry.
    fn finish(self, jobs: [String; 2], acc: &mut Collected) {
        let sol = &self.leg.solution;
        let [dpc, dac, dpt, dat] = self.pose_diffs();
        let n_frames = self.n_frames;
        acc.legs.push(LegSummary {
            leg: sol.leg.clone(),
            folder: self.leg.folder.clone(),
            samples: self.leg.rows.len(),
            frames: n_frames,
            scale: sol.scale,
            hemisphere: sol.hemisphere,
            x: sol.x,
            camera_position_diff_m: dpc,
            camera_attitude_diff_rad: dac,
            target_position_diff_m: dpt,
            target_attitude_diff_rad: dat,
            max_pointing_error_px: self.max_pe,
            min_visible_leds: if n_frames == 0 { 0 } else { self.min_leds },
            max_visible_leds: self.max_leds,
            joint_limit_violations: self.violations,
            jobs,
            exposure: self.exposure.clone(),
        });
        if let Some(e) = self.exposure {
            acc.exposure_legs.push(serde_json::json!({
                "leg": sol.leg,
                "lamp_distance_ref_m": e.lamp_distance_ref_m,
                "exposure_factor_min": e.exposure_factor_min,
                "exposure_factor_max": e.exposure_factor_max,
                "frames": self.exposure_frames,
            }));
        }
    }
}

impl Export<'_> {
    /// Render phase: the output folders (and `masks/classes.json` when frames are rendered),
    /// then leg by leg every K-th sample's frame, mask, label and `poses.csv` line, the leg's
    /// job files and its summary.
    pub(super) fn render(&mut self) -> Result<(), DatasetError> {
        let (out, opts) = (self.out, self.opts);
        for sub in ["frames", "labels", "jobs"] {
            create_dir_all(&out.join(sub))?;
        }
        self.rays = if opts.frames {
            write_classes(out)?;
            Some(SceneRays::new(&self.camera, opts.supersampling))
        } else {
            None
        };
        let total: usize = self.legs.iter().map(|l| l.rows.len().div_ceil(opts.every)).sum();
        let pb = self
            .progress
            .insert(crate::progress::bar(total as u64, "dataset".into(), "frames"));
        // The exposure columns, section and notes appear only when some piece's distance moves.
        self.any_moves = self.legs.iter().any(|l| l.piece.distance_moves());
        let cx = Shared {
            out,
            opts,
            camera: &self.camera,
            rays: self.rays.as_ref(),
            any_moves: self.any_moves,
            pb,
        };
        for (leg, shape) in self.legs.iter().zip(&self.shapes) {
            let mut lf = LegFrames::new(leg, shape, opts);
            for k in (0..leg.rows.len()).step_by(opts.every) {
                lf.frame(&cx, k, &mut self.frames)?;
            }
            let (jobs, placeholder) = lf.write_jobs(&cx)?;
            self.frames.any_placeholder |= placeholder;
            lf.finish(jobs, &mut self.frames);
        }
        Ok(())
    }
}
