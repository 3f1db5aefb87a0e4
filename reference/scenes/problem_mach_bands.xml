<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <!-- phongref setup 'problem_mach_bands': Mach bands (Foley §16.2.4): a 10-sided cylinder, Gouraud-shaded; the intensity is continuous across each edge but its slope jumps there, and the eye sees bands. -->
    <integrator type="classic">
        <rgb name="Ia" value="0.2, 0.2, 0.2" />
        <rgb name="background" value="0.0, 0.0, 0.0" />
        <boolean name="shadows" value="false" />
        <point name="eye" x="0.0" y="0.0" z="5.0" />
        <string name="gouraud_meshes" value="object_0" />
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40.0" />
        <string name="fov_axis" value="x" />
        <float name="near_clip" value="1e-05" />
        <float name="far_clip" value="100000000.0" />
        <transform name="to_world">
            <lookat origin="0.0, 0.0, 5.0" target="0.0, 0.0, 0.0" up="0.0, 1.0, 0.0" />
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="160" />
            <integer name="height" value="120" />
            <string name="pixel_format" value="rgb" />
            <string name="component_format" value="float32" />
            <rfilter type="box" />
        </film>
        <sampler type="stratified">
            <integer name="sample_count" value="1" />
            <boolean name="jitter" value="false" />
        </sampler>
    </sensor>
    <bsdf type="classic_phong" id="mat_grey">
        <rgb name="ki" value="0.0, 0.0, 0.0" />
        <float name="ka" value="0.2" />
        <float name="kd" value="0.8" />
        <float name="ks" value="0.0" />
        <float name="n" value="1.0" />
        <rgb name="Od" value="0.85, 0.85, 0.85" />
        <rgb name="Os" value="1.0, 1.0, 1.0" />
        <string name="lobe" value="phong" />
    </bsdf>
    <emitter type="directional" id="light_0">
        <vector name="direction" x="1.0" y="-0.3" z="-1.0" />
        <rgb name="irradiance" value="1.0, 1.0, 1.0" />
    </emitter>
    <shape type="ply" id="object_0">
        <string name="filename" value="problem_mach_bands.object_0.ply" />
        <boolean name="face_normals" value="false" />
        <ref id="mat_grey" name="bsdf" />
        <emitter type="area">
            <texture type="mesh_attribute" name="radiance">
                <string name="name" value="vertex_color" />
            </texture>
        </emitter>
    </shape>
</scene>
