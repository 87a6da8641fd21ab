// Contacts pass: for each particle, gather the forces and torques of its particle–particle
// contacts (over its neighbour list) and particle–wall contacts, carrying each contact's
// tangential spring from the previous step's history slots (keyed by the partner's id).
// Mirror: src/cpu/contacts.rs, whose comments state the conventions (t = (n_z, −n_x); the
// normal force may turn attractive at the end of a damped contact).

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> frames: array<BaseFrame>;
@group(0) @binding(2) var<storage, read_write> control: Control;
@group(0) @binding(3) var<storage, read> walls: array<Wall>;
@group(0) @binding(4) var<storage, read> particles: array<Particle>;
@group(0) @binding(5) var<storage, read> lists: array<u32>;
@group(0) @binding(6) var<storage, read> list_count: array<u32>;
@group(0) @binding(7) var<storage, read> slots_in: array<Slot>;
@group(0) @binding(8) var<storage, read_write> slots_out: array<Slot>;
@group(0) @binding(9) var<storage, read_write> forces: array<Force>;

// the history slots, read from the previous step's and written to this step's
fn slot_in(k: u32) -> Slot {
    return slots_in[k];
}

fn slot_out(k: u32, s: Slot) {
    slots_out[k] = s;
}
// @item

struct Geometry {
    delta_n: f32,
    n: vec2<f32>,
    v_rel: vec2<f32>,
    spin: f32,
    omega_rel: f32,
    r_eff: f32,
    i_eff: f32,
}

// f_n, f_t, rolling torque, new tangential spring
fn contact_law(law: Law, c_n: f32, c_t: f32, g: Geometry, delta_t_old: f32, dt: f32) -> vec4<f32> {
    // normal component
    let v_n = g.v_rel.x * g.n.x + g.v_rel.y * g.n.y;
    let f_ne = law.k_n * g.delta_n;
    let f_n = f_ne - c_n * v_n - law.cohesion;
    // tangential spring, integrated over the contact's life
    let v_t = g.v_rel.x * g.n.y - g.v_rel.y * g.n.x - g.spin;
    var delta_t = delta_t_old + v_t * dt;
    let delta_t_max = law.delta_r * g.delta_n;
    var f_t: f32;
    if (abs(delta_t) > delta_t_max) {
        // gross sliding: the spring stops growing, friction μF_NE opposes the slip
        let s = select(-1.0, 1.0, delta_t >= 0.0);
        delta_t = s * delta_t_max;
        f_t = -s * (law.mu * f_ne);
    } else {
        f_t = -law.k_t * delta_t - c_t * v_t;
    }
    // rolling resistance, never reversing the relative rolling within one step
    var torque_roll = 0.0;
    if (law.mu_roll > 0.0 && g.omega_rel != 0.0) {
        let m = min(law.mu_roll * g.r_eff * f_ne, g.i_eff * abs(g.omega_rel) / dt);
        torque_roll = select(m, -m, g.omega_rel > 0.0);
    }
    return vec4<f32>(f_n, f_t, torque_roll, delta_t);
}

fn closest_on_segment(p: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> vec2<f32> {
    let ab = b - a;
    let ap = p - a;
    let len2 = ab.x * ab.x + ab.y * ab.y;
    var s = 0.0;
    if (len2 > 0.0) {
        s = clamp((ap.x * ab.x + ap.y * ab.y) / len2, 0.0, 1.0);
    }
    return vec2<f32>(a.x + s * ab.x, a.y + s * ab.y);
}

fn history(i: u32, partner: u32) -> f32 {
    for (var k = 0u; k < MAX_SLOTS; k = k + 1u) {
        let s = slot_in(i * MAX_SLOTS + k);
        if (s.partner == partner) {
            return s.delta_t;
        }
        if (s.partner == EMPTY) {
            break;
        }
    }
    return 0.0;
}

fn damping(table: array<vec4<f32>, 4>, a: u32, b: u32) -> f32 {
    return table[a][b];
}

// what one particle gathers over its contacts, in the order it meets them
struct Gathered {
    force: vec2<f32>,
    torque: f32,
    base_fz: f32,
    n_contacts: u32,
}

// adds contact c (f_n, f_t, rolling torque, new spring) with `partner` along n to what
// particle i (of radius r) gathers, and keeps its spring in the next free slot
fn add_contact(acc: ptr<function, Gathered>, i: u32, r: f32, partner: u32, n: vec2<f32>, c: vec4<f32>) {
    (*acc).force.x = (*acc).force.x + (c.x * n.x + c.y * n.y);
    (*acc).force.y = (*acc).force.y + (c.x * n.y + c.y * -n.x);
    (*acc).torque = (*acc).torque + (-r * c.y + c.z);
    if ((*acc).n_contacts < MAX_SLOTS) {
        slot_out(i * MAX_SLOTS + (*acc).n_contacts, Slot(partner, c.w));
    }
    (*acc).n_contacts = (*acc).n_contacts + 1u;
}

// contacts on one particle: i indexes them over all replicas.
fn contacts_item(i: u32, step: u32) {
    let frame = frames[step * params.replicas + replica_of(params, i)];
    let me = particles[i];
    let sp = me.species;
    let mi = params.species[sp];
    let dt = params.delta_t;
    var acc = Gathered(vec2<f32>(0.0, 0.0), 0.0, 0.0, 0u);

    // particle–particle, over the neighbour list
    let count = list_count[i];
    for (var k = 0u; k < count; k = k + 1u) {
        let j = lists[i * MAX_NEIGHBOURS + k];
        let other = particles[j];
        // the high parts of nearby centres subtract exactly; the low parts refine
        let d = (me.pos - other.pos) + (me.pos_lo - other.pos_lo);
        let dist2 = d.x * d.x + d.y * d.y;
        let r_sum = me.radius + other.radius;
        if (dist2 >= r_sum * r_sum || dist2 == 0.0) {
            continue;
        }
        let dist = sqrt(dist2);
        let inv = 1.0 / dist;
        let n = vec2<f32>(d.x * inv, d.y * inv);
        let so = other.species;
        let mj = params.species[so];
        var g: Geometry;
        g.delta_n = r_sum - dist;
        g.n = n;
        g.v_rel = me.vel - other.vel;
        g.spin = me.radius * me.omega + other.radius * other.omega;
        g.omega_rel = me.omega - other.omega;
        g.r_eff = me.radius * other.radius / r_sum;
        g.i_eff = mi.inertia * mj.inertia / (mi.inertia + mj.inertia);
        let c = contact_law(params.particle, damping(params.c_n_pp, sp, so), damping(params.c_t_pp, sp, so), g, history(i, j), dt);
        add_contact(&acc, i, me.radius, j, n, c);
    }

    // particle–wall, in the container frame
    let pc = vec2<f32>(me.pos.x + me.pos_lo.x, (me.pos.y - frame.base_z) + (me.pos_lo.y - frame.base_z_lo));
    let r = me.radius;
    for (var w = 0u; w < params.n_walls; w = w + 1u) {
        let wall = walls[w];
        if (pc.x + r < min(wall.a.x, wall.b.x) || pc.x - r > max(wall.a.x, wall.b.x)
            || pc.y + r < min(wall.a.y, wall.b.y) || pc.y - r > max(wall.a.y, wall.b.y)) {
            continue;
        }
        let q = closest_on_segment(pc, wall.a, wall.b);
        let d = pc - q;
        let dist2 = d.x * d.x + d.y * d.y;
        if (dist2 >= r * r || dist2 == 0.0) {
            continue;
        }
        let dist = sqrt(dist2);
        let n = vec2<f32>(d.x / dist, d.y / dist);
        var g: Geometry;
        g.delta_n = r - dist;
        g.n = n;
        g.v_rel = vec2<f32>(me.vel.x, me.vel.y - frame.base_vz);
        g.spin = me.radius * me.omega;
        g.omega_rel = me.omega;
        g.r_eff = me.radius;
        g.i_eff = mi.inertia;
        let id = WALL_ID + w;
        let c = contact_law(params.wall, params.c_n_pw[sp], params.c_t_pw[sp], g, history(i, id), dt);
        add_contact(&acc, i, me.radius, id, n, c);
        if (w == 0u) {
            acc.base_fz = acc.base_fz + (c.x * n.y - c.y * n.x);
        }
    }
    // the list ends at the first empty slot; what lies after it is never read
    if (acc.n_contacts < MAX_SLOTS) {
        slot_out(i * MAX_SLOTS + acc.n_contacts, Slot(EMPTY, 0.0));
    }
    forces[i] = Force(acc.force, acc.torque, acc.base_fz);
    if (acc.n_contacts > MAX_SLOTS) {
        atomicMax(&control.slot_needed, acc.n_contacts);
        atomicMax(&control.slot_particle, i + 1u);
    }
}

// @entry
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.n_particles) {
        return;
    }
    contacts_item(i, control.step);
}
