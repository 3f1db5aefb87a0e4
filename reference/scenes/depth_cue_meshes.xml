<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'depth_cue_meshes': Depth cueing where each shading mode evaluates the model (Foley eq. 16.11 with §16.2): three 16×12 uv spheres receding into fog, flat, Gouraud and Phong-shaded (near to far); so is computed from the distance from the eye of each triangle's centroid (flat), of each vertex (Gouraud, then interpolated with the colour) and of each point (Phong). -->
    <integrator type="classic">
        <rgb name="Ia" value="0.3, 0.3, 0.3" />
        <rgb name="background" value="0.6, 0.65, 0.7" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="1.0" z="6.0" />
        <string name="flat_meshes" value="object_0" />
        <string name="gouraud_meshes" value="object_1" />
        <boolean name="depth_cue" value="true" />
        <rgb name="dc_colour" value="0.6, 0.65, 0.7" />
        <float name="dc_near" value="4.0" />
        <float name="dc_far" value="13.0" />
        <float name="dc_s_near" value="1.0" />
        <float name="dc_s_far" value="0.1" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="50.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 1.0, 6.0" target="0.0, 0.0, -1.5" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="128" />
            <integer name="height" value="96" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="4" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_red">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.4" />
        <float name="kd" value="0.7" />
        <float name="ks" value="0.3" />
        <float name="n" value="20.0" />
        <rgb name="Od" value="0.9, 0.15, 0.1" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="directional" id="light_0">
        <vector name="direction" x="-0.5" y="-1.0" z="-0.6" />
        <rgb name="irradiance" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="depth_cue_meshes.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_red" name="bsdf" />
        <emitter type="area">
            <texture type="mesh_attribute" name="radiance">
                <string name="name" value="face_color" />
            </texture>
        </emitter>
    </shape>
    <shape type="ply" id="object_1">
        <string name="filename" value="depth_cue_meshes.object_1.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_red" name="bsdf" />
        <emitter type="area">
            <texture type="mesh_attribute" name="radiance">
                <string name="name" value="vertex_color" />
            </texture>
        </emitter>
    </shape>
    <shape type="ply" id="object_2">
        <string name="filename" value="depth_cue_meshes.object_2.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_red" name="bsdf" />
    </shape>
</scene>
